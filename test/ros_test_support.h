#pragma once

// Helpers of the rostests that talk to a running node.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include "hull_modelling/ros/core_parameter.h"

namespace hull_modelling {
namespace test {

/// Polls `done` (wall time, every 20 ms) until it holds or `seconds` pass;
/// whether it held.
template <typename Pred>
bool waitFor(Pred done, double seconds) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(seconds);
  while (!done()) {
    if (ros::WallTime::now() >= deadline) return false;
    ros::WallDuration(0.02).sleep();
  }
  return true;
}

/// The latest message of a topic and how many came.
template <typename Msg>
class Latest {
 public:
  Latest(ros::NodeHandle& nh, const std::string& topic) {
    sub_ = nh.subscribe<Msg>(topic, 100, [this](const typename Msg::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      latest_ = *m;
      ++count_;
      cv_.notify_all();
    });
  }
  bool connected() const { return sub_.getNumPublishers() > 0; }
  size_t count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  Msg latest() {
    std::lock_guard<std::mutex> lock(mutex_);
    return latest_;
  }
  /// Waits for more than `count` messages; the latest then, nullopt on timeout.
  std::optional<Msg> waitForMoreThan(size_t count, double seconds = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                      [&] { return count_ > count; })) {
      return std::nullopt;
    }
    return latest_;
  }
  /// Waits until a message satisfies `pred`; the latest message then (or the last).
  template <typename Pred>
  Msg waitUntil(Pred pred, double seconds = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                 [&] { return count_ > 0 && pred(latest_); });
    return latest_;
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  Msg latest_;
  size_t count_ = 0;
};

/// Expects each parameter on the parameter server under `node` (as a launch
/// file's config loads it) at the value its field holds (the core's default).
inline void expectParametersAtDefaults(const std::string& node,
                                       const std::vector<conversions::CoreParameter>& params) {
  for (const conversions::CoreParameter& p : params) {
    const std::string name = node + "/" + p.name;
    std::visit(
        [&](auto* field) {
          using T = std::remove_pointer_t<decltype(field)>;
          if constexpr (std::is_same_v<T, std::string> || std::is_same_v<T, bool> ||
                        std::is_same_v<T, int>) {
            T value{};
            ASSERT_TRUE(ros::param::get(name, value)) << name;
            EXPECT_EQ(value, *field) << name;
          } else if constexpr (std::is_same_v<T, size_t>) {
            int value = -1;
            ASSERT_TRUE(ros::param::get(name, value)) << name << " (an integer)";
            EXPECT_EQ(static_cast<size_t>(value), *field) << name;
          } else {
            double value = std::nan("");
            ASSERT_TRUE(ros::param::get(name, value)) << name;
            const double expected = static_cast<double>(*field);
            EXPECT_NEAR(value, expected, 1e-6 * std::max(1.0, std::abs(expected))) << name;
          }
        },
        p.field);
  }
}

/// A diagnostic status's key-values.
struct DiagnosticValues {
  std::map<std::string, std::string> values;
  bool empty() const { return values.empty(); }
  /// The value of `key` as a count; 0 when absent.
  size_t count(const std::string& key) const {
    const auto it = values.find(key);
    return it == values.end() ? 0 : std::stoul(it->second);
  }
};

/// The latest values of each /diagnostics status whose name holds one of `nodes`.
class DiagnosticsCollector {
 public:
  DiagnosticsCollector(ros::NodeHandle& nh, std::vector<std::string> nodes)
      : nodes_(std::move(nodes)) {
    sub_ = nh.subscribe<diagnostic_msgs::DiagnosticArray>("/diagnostics", 50,
                                                          &DiagnosticsCollector::onMessage, this);
  }
  DiagnosticValues latest(const std::string& node) const {
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto it = latest_.find(node);
    return it == latest_.end() ? DiagnosticValues() : it->second;
  }

 private:
  void onMessage(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg) {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (const diagnostic_msgs::DiagnosticStatus& s : msg->status) {
      for (const std::string& node : nodes_) {
        if (s.name.find(node) == std::string::npos) continue;
        DiagnosticValues v;
        for (const diagnostic_msgs::KeyValue& kv : s.values) v.values[kv.key] = kv.value;
        latest_[node] = v;
      }
    }
  }

  std::vector<std::string> nodes_;
  mutable std::mutex mutex_;
  std::map<std::string, DiagnosticValues> latest_;
  ros::Subscriber sub_;
};

}  // namespace test
}  // namespace hull_modelling
