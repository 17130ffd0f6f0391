#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/common/work_slot.h"

using hull_modelling::common::WorkSlot;
using Slot = WorkSlot<int>;

TEST(WorkSlot, ReplaceWaitingHandsOutTheNewestAndCountsTheReplaced) {
  Slot slot(Slot::Policy::kReplaceWaiting);
  EXPECT_FALSE(slot.waiting());
  EXPECT_TRUE(slot.put(1));
  EXPECT_TRUE(slot.put(2));  // 1 was waiting: replaced
  EXPECT_EQ(slot.dropped(), 1u);
  EXPECT_TRUE(slot.waiting());
  EXPECT_EQ(slot.take(), std::optional<int>(2));
  EXPECT_FALSE(slot.waiting());
  // While the worker works on 2, one item may wait; nothing is dropped for it.
  EXPECT_TRUE(slot.put(3));
  EXPECT_EQ(slot.dropped(), 1u);
  EXPECT_TRUE(slot.put(4));
  EXPECT_TRUE(slot.put(5));
  EXPECT_EQ(slot.dropped(), 3u);
  slot.done();  // no effect under this policy
  EXPECT_EQ(slot.take(), std::optional<int>(5));
  EXPECT_EQ(slot.dropped(), 3u);
}

TEST(WorkSlot, DropWhileBusyKeepsTheFirstUntilTheWorkerIsDone) {
  Slot slot(Slot::Policy::kDropWhileBusy);
  EXPECT_TRUE(slot.put(1));
  EXPECT_FALSE(slot.put(2));  // 1 waits: busy
  EXPECT_EQ(slot.dropped(), 1u);
  EXPECT_EQ(slot.take(), std::optional<int>(1));
  EXPECT_FALSE(slot.put(3));  // 1 is being worked on: still busy
  EXPECT_EQ(slot.dropped(), 2u);
  slot.done();
  EXPECT_TRUE(slot.put(4));
  // A second done() for the item taken before (e.g. once its work is done and
  // again after its results are out) leaves 4 waiting and the slot busy.
  slot.done();
  EXPECT_FALSE(slot.put(5));
  EXPECT_EQ(slot.dropped(), 3u);
  EXPECT_EQ(slot.take(), std::optional<int>(4));
  slot.done();
  EXPECT_TRUE(slot.put(6));
  EXPECT_EQ(slot.dropped(), 3u);
}

TEST(WorkSlot, CloseWakesAWaitingWorkerAndRefusesItems) {
  for (const Slot::Policy policy : {Slot::Policy::kReplaceWaiting, Slot::Policy::kDropWhileBusy}) {
    Slot slot(policy);
    std::optional<int> got = 7;
    std::thread worker([&] { got = slot.take(); });
    slot.close();
    worker.join();
    EXPECT_FALSE(got.has_value());
    EXPECT_FALSE(slot.put(1));
    EXPECT_EQ(slot.dropped(), 0u);  // refused, not dropped
    EXPECT_FALSE(slot.take().has_value());
  }
  // An item still waiting at close is not handed out.
  Slot slot(Slot::Policy::kReplaceWaiting);
  EXPECT_TRUE(slot.put(1));
  slot.close();
  EXPECT_FALSE(slot.take().has_value());
}

TEST(WorkSlot, MovesItemsThatCannotBeCopied) {
  WorkSlot<std::unique_ptr<int>> slot(WorkSlot<std::unique_ptr<int>>::Policy::kReplaceWaiting);
  EXPECT_TRUE(slot.put(std::make_unique<int>(3)));
  std::optional<std::unique_ptr<int>> item = slot.take();
  ASSERT_TRUE(item && *item);
  EXPECT_EQ(**item, 3);
}

// A producer faster than the worker: every item is either handed out, in order,
// or counted as dropped, whatever the thread timing.
TEST(WorkSlot, EveryItemIsHandedOutOrCountedUnderEitherPolicy) {
  const int n = 20000;
  for (const Slot::Policy policy : {Slot::Policy::kReplaceWaiting, Slot::Policy::kDropWhileBusy}) {
    Slot slot(policy);
    std::vector<int> taken;
    std::thread worker([&] {
      while (const std::optional<int> item = slot.take()) {
        taken.push_back(*item);
        slot.done();
        // kReplaceWaiting never drops the newest: the last item always comes.
        if (policy == Slot::Policy::kReplaceWaiting && *item == n - 1) return;
      }
    });
    for (int i = 0; i < n; ++i) slot.put(i);
    if (policy == Slot::Policy::kDropWhileBusy) {
      while (slot.waiting()) std::this_thread::yield();
      slot.close();  // the item being worked on is still recorded
    }
    worker.join();
    ASSERT_FALSE(taken.empty());
    EXPECT_EQ(taken.size() + slot.dropped(), static_cast<size_t>(n));
    for (size_t i = 1; i < taken.size(); ++i) ASSERT_LT(taken[i - 1], taken[i]) << i;
    if (policy == Slot::Policy::kReplaceWaiting) {
      EXPECT_EQ(taken.back(), n - 1);
    } else {
      EXPECT_EQ(taken.front(), 0);  // the first never finds the worker busy
    }
  }
}
