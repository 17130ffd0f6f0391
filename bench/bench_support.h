#pragma once

// Reporting for the benchmark programs run by scripts/bench. Each measurement is
// printed as one line that scripts/bench collects:
//   BENCH <name> <value> <unit> target <op> <target> <met|missed>

#include <cstdio>
#include <ctime>
#include <string>

namespace hull_modelling {
namespace bench {

/// Prints a measurement against its target; returns whether the target is met.
inline bool report(const std::string& name, double value, const std::string& unit, double target,
                   bool higher_is_better) {
  const bool met = higher_is_better ? value >= target : value <= target;
  std::printf("BENCH %s %.6g %s target %s %.6g %s\n", name.c_str(), value, unit.c_str(),
              higher_is_better ? ">=" : "<=", target, met ? "met" : "missed");
  std::fflush(stdout);
  return met;
}

/// Prints a measurement that has no target (for information).
inline void info(const std::string& name, double value, const std::string& unit) {
  std::printf("BENCH %s %.6g %s\n", name.c_str(), value, unit.c_str());
  std::fflush(stdout);
}

/// CPU time of the calling thread, s: what a measurement "on one core" counts,
/// whatever else the machine runs.
inline double threadSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

}  // namespace bench
}  // namespace hull_modelling
