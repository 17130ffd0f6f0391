#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "hull_modelling/common/progress.h"
#include "hull_modelling/common/timing.h"

using namespace hull_modelling::common;

TEST(Progress, FormatShowsPercentageRateAndTimeLeft) {
  // 25 of 100 in 5 s: 5 items/s, 75 left -> 15 s.
  EXPECT_EQ(ProgressReporter::format("sweeps", 25, 100, 5.0),
            "sweeps:  25.0% 25/100, 5.0/s, 00:15 left");
  EXPECT_EQ(ProgressReporter::format("sweeps", 0, 100, 0.0),
            "sweeps:   0.0% 0/100, 0.0/s, --:-- left");
  EXPECT_EQ(ProgressReporter::format("points", 7200, 0, 3600.0),
            "points: 7200, 2.0/s, 1:00:00 elapsed");
}

TEST(Progress, WritesToTheGivenStreamAndEndsTheLine) {
  char* buffer = nullptr;
  size_t size = 0;
  std::FILE* stream = open_memstream(&buffer, &size);
  {
    ProgressReporter progress("frames", 4, stream);
    EXPECT_TRUE(progress.enabled());
    progress.update(1);
    progress.increment();
    progress.finish();
  }
  std::fclose(stream);
  const std::string out(buffer, size);
  free(buffer);
  EXPECT_NE(out.find("frames:  25.0% 1/4"), std::string::npos) << out;
  EXPECT_NE(out.find("frames:  50.0% 2/4"), std::string::npos)
      << out;  // finish draws the last count
  EXPECT_EQ(out.back(), '\n');
}

TEST(Progress, QuietReporterPrintsNothing) {
  ProgressReporter progress("x", 10, /*quiet=*/true);
  EXPECT_FALSE(progress.enabled());
  progress.update(5);
  EXPECT_EQ(progress.done(), 5u);
}

TEST(Timing, ScopedTimerAccumulates) {
  TimingStats stats;
  for (int i = 0; i < 3; ++i) {
    ScopedTimer timer("step", stats);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const TimingStats::Entry e = stats.get("step");
  EXPECT_EQ(e.count, 3u);
  EXPECT_GE(e.min, 0.002);
  EXPECT_GE(e.total, 0.006);
  EXPECT_LE(e.min, e.max);
  EXPECT_NE(stats.report().find("step"), std::string::npos);
  EXPECT_EQ(stats.get("other").count, 0u);
  stats.clear();
  EXPECT_TRUE(stats.entries().empty());
}

TEST(Timing, PercentileIsTheNearestSample) {
  EXPECT_EQ(percentile({}, 0.5), 0.0);
  EXPECT_EQ(percentile({3.0, 1.0, 2.0}, 0.5), 2.0);
  EXPECT_EQ(percentile({4.0, 1.0, 3.0, 2.0}, 0.5), 3.0);  // index round(1.5) = 2
  EXPECT_EQ(percentile({5.0, 1.0, 4.0, 2.0, 3.0}, 0.95), 5.0);
  EXPECT_EQ(percentile({5.0, 1.0, 4.0, 2.0, 3.0}, 0.0), 1.0);
}
