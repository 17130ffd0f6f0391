#include "hull_modelling/common/timing.h"

#include <algorithm>
#include <cstdio>

namespace hull_modelling {
namespace common {

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  const size_t i = std::min(values.size() - 1, static_cast<size_t>(p * (values.size() - 1) + 0.5));
  std::nth_element(values.begin(), values.begin() + i, values.end());
  return values[i];
}

void TimingStats::add(const std::string& name, double seconds) {
  std::lock_guard<std::mutex> lock(mutex_);
  Entry& e = entries_[name];
  e.min = e.count ? std::min(e.min, seconds) : seconds;
  e.max = e.count ? std::max(e.max, seconds) : seconds;
  e.total += seconds;
  ++e.count;
}

TimingStats::Entry TimingStats::get(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = entries_.find(name);
  return it == entries_.end() ? Entry{} : it->second;
}

std::map<std::string, TimingStats::Entry> TimingStats::entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_;
}

void TimingStats::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.clear();
}

std::string TimingStats::report() const {
  std::string out;
  char line[256];
  for (const auto& [name, e] : entries()) {
    std::snprintf(line, sizeof(line),
                  "%-32s n=%-7zu mean %9.3f ms  min %9.3f  max %9.3f  total %10.3f s\n",
                  name.c_str(), e.count, e.mean() * 1e3, e.min * 1e3, e.max * 1e3, e.total);
    out += line;
  }
  return out;
}

TimingStats& TimingStats::global() {
  static TimingStats stats;
  return stats;
}

}  // namespace common
}  // namespace hull_modelling
