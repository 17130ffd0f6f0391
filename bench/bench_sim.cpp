// Speed of the survey simulator: 60 s of MAV flight (OS1-64, 1024 columns, 10 Hz)
// written to a bag, against the target of less than 60 s on one core.

#include <sys/resource.h>

#include <cstdio>
#include <filesystem>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/ros/survey_writer.h"

using namespace hull_modelling;

namespace {

double cpuSeconds() {
  rusage usage;
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
         1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

}  // namespace

int main() {
  const std::string out = "/tmp/hull_modelling_bench_sim";
  std::filesystem::remove_all(out);
  sim::SurveyConfig config;
  config.world = "hull";
  config.scenario = "mav";
  config.duration = 60.0;
  conversions::SurveyWriteOptions options;
  options.quiet = true;
  const double cpu0 = cpuSeconds();
  common::Stopwatch watch;
  const auto result = conversions::writeSurvey(config, out, options);
  const double wall = watch.seconds();
  const double cpu = cpuSeconds() - cpu0;
  bench::info("sim.mav_60s.sweeps", static_cast<double>(result.sweeps), "sweeps");
  bench::info("sim.mav_60s.bag_size", std::filesystem::file_size(result.bag_path) / 1e9, "GB");
  bench::info("sim.mav_60s.cpu_time", cpu, "s");
  const bool met = bench::report("sim.mav_60s.wall_time", wall, "s", 60.0, false);
  std::filesystem::remove_all(out);
  return met ? 0 : 1;
}
