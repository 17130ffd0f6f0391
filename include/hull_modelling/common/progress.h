#pragma once

#include <cstddef>
#include <cstdio>
#include <string>

#include "hull_modelling/common/timing.h"

namespace hull_modelling {
namespace common {

/// Shows the progress of long offline work on stderr as one refreshed line:
/// label, percentage, count, rate and time left. Silent when stderr is not a
/// terminal, when `quiet` is set, or when the HULL_MODELLING_QUIET environment
/// variable is set, so logs and CI output stay clean.
class ProgressReporter {
 public:
  /// total = 0 means unknown: the count and rate are shown without a percentage.
  ProgressReporter(std::string label, size_t total, bool quiet = false);
  /// Writes to `stream` regardless of whether it is a terminal (for tests).
  ProgressReporter(std::string label, size_t total, std::FILE* stream);
  ~ProgressReporter();

  /// Sets the number of items done; redraws at most 10 times per second.
  void update(size_t done);
  void increment(size_t n = 1) { update(done_ + n); }
  /// Draws the final line and a newline (called by the destructor if needed).
  void finish();

  bool enabled() const { return stream_ != nullptr; }
  size_t done() const { return done_; }

  /// The line drawn for `done` items after `elapsed` seconds.
  static std::string format(const std::string& label, size_t done, size_t total, double elapsed);

 private:
  void draw();

  std::string label_;
  size_t total_;
  size_t done_ = 0;
  std::FILE* stream_ = nullptr;
  Stopwatch watch_;
  double last_draw_ = -1.0;
  bool finished_ = false;
};

}  // namespace common
}  // namespace hull_modelling
