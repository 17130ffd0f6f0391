#pragma once

// A one-deep hand-off from producers (e.g. a subscriber callback) to one worker
// thread: the producer never waits, items that cannot be taken are dropped and
// counted.

#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <optional>
#include <utility>

namespace hull_modelling {
namespace common {

template <typename T>
class WorkSlot {
 public:
  enum class Policy {
    /// One item may wait while the worker works; a new item replaces the one
    /// waiting, which is dropped (the worker always gets the newest).
    kReplaceWaiting,
    /// The worker is busy from put() until done(); an item put while it is busy
    /// is dropped (the worker gets every item it has time for, in order).
    kDropWhileBusy,
  };

  explicit WorkSlot(Policy policy) : policy_(policy) {}
  WorkSlot(const WorkSlot&) = delete;
  WorkSlot& operator=(const WorkSlot&) = delete;

  /// Hands `item` over; false when it was dropped (kDropWhileBusy) or the slot is
  /// closed (not counted as dropped).
  bool put(T item) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return false;
      if (policy_ == Policy::kDropWhileBusy) {
        if (busy_) {
          ++dropped_;
          return false;
        }
        busy_ = true;
      } else if (waiting_) {
        ++dropped_;
      }
      waiting_ = std::move(item);
    }
    cv_.notify_one();
    return true;
  }

  /// Waits for an item; empty once the slot is closed (an item still waiting then
  /// is not handed out).
  std::optional<T> take() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return closed_ || waiting_.has_value(); });
    if (closed_) return std::nullopt;
    std::optional<T> item = std::move(waiting_);
    waiting_.reset();
    return item;
  }

  /// The worker is done with the item it took: under kDropWhileBusy the slot
  /// accepts items again (unless one is already waiting). May be called again.
  void done() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!waiting_) busy_ = false;
  }

  /// Wakes take() for good; later items are refused.
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    cv_.notify_all();
  }

  /// Items dropped so far.
  size_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }
  /// True while an item waits for the worker.
  bool waiting() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return waiting_.has_value();
  }

 private:
  const Policy policy_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<T> waiting_;
  bool busy_ = false;
  bool closed_ = false;
  size_t dropped_ = 0;
};

}  // namespace common
}  // namespace hull_modelling
