#include "hull_modelling/common/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>

namespace hull_modelling {
namespace common {

namespace {

std::string formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%02ld:%02ld", s / 60, s % 60);
  }
  return buf;
}

}  // namespace

ProgressReporter::ProgressReporter(std::string label, size_t total, bool quiet)
    : label_(std::move(label)), total_(total) {
  const bool env_quiet = std::getenv("HULL_MODELLING_QUIET") != nullptr;
  if (!quiet && !env_quiet && ::isatty(STDERR_FILENO)) stream_ = stderr;
}

ProgressReporter::ProgressReporter(std::string label, size_t total, std::FILE* stream)
    : label_(std::move(label)), total_(total), stream_(stream) {}

ProgressReporter::~ProgressReporter() {
  if (!finished_) finish();
}

std::string ProgressReporter::format(const std::string& label, size_t done, size_t total,
                                     double elapsed) {
  const double rate = elapsed > 0 ? done / elapsed : 0.0;
  char buf[256];
  if (total > 0) {
    const double fraction = std::min(1.0, static_cast<double>(done) / total);
    const double left = rate > 0 ? (total - std::min(done, total)) / rate : NAN;
    std::snprintf(buf, sizeof(buf), "%s: %5.1f%% %zu/%zu, %.1f/s, %s left", label.c_str(),
                  100.0 * fraction, done, total, rate, formatDuration(left).c_str());
  } else {
    std::snprintf(buf, sizeof(buf), "%s: %zu, %.1f/s, %s elapsed", label.c_str(), done, rate,
                  formatDuration(elapsed).c_str());
  }
  return buf;
}

void ProgressReporter::update(size_t done) {
  done_ = done;
  if (!stream_) return;
  const double now = watch_.seconds();
  if (last_draw_ >= 0 && now - last_draw_ < 0.1) return;
  last_draw_ = now;
  draw();
}

void ProgressReporter::draw() {
  std::fprintf(stream_, "\r%s\033[K", format(label_, done_, total_, watch_.seconds()).c_str());
  std::fflush(stream_);
}

void ProgressReporter::finish() {
  if (finished_) return;
  finished_ = true;
  if (!stream_) return;
  draw();
  std::fputc('\n', stream_);
  std::fflush(stream_);
}

}  // namespace common
}  // namespace hull_modelling
