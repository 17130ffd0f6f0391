#pragma once

#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace hull_modelling {
namespace common {

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  void restart() { start_ = std::chrono::steady_clock::now(); }
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// The p-quantile (0..1) of `values`, the nearest sample; 0 for no values.
double percentile(std::vector<double> values, double p);

/// Named timing statistics, safe to update from several threads.
class TimingStats {
 public:
  struct Entry {
    size_t count = 0;
    double total = 0.0;
    double min = 0.0;
    double max = 0.0;
    double mean() const { return count ? total / count : 0.0; }
  };

  void add(const std::string& name, double seconds);
  Entry get(const std::string& name) const;
  std::map<std::string, Entry> entries() const;
  void clear();
  /// One line per timer: name, count, mean, min, max and total in milliseconds.
  std::string report() const;

  /// The process-wide instance used by ScopedTimer by default.
  static TimingStats& global();

 private:
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
};

/// Adds the time between construction and destruction to a TimingStats entry.
class ScopedTimer {
 public:
  explicit ScopedTimer(std::string name, TimingStats& stats = TimingStats::global())
      : name_(std::move(name)), stats_(stats) {}
  ~ScopedTimer() { stats_.add(name_, watch_.seconds()); }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  std::string name_;
  TimingStats& stats_;
  Stopwatch watch_;
};

}  // namespace common
}  // namespace hull_modelling
