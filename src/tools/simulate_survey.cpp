// simulate_survey: writes a simulated inspection as a ROS bag with its ground truth.

#include <cstdio>

#include <CLI/CLI.hpp>

#include "hull_modelling/common/timing.h"
#include "hull_modelling/ros/survey_writer.h"

namespace hm = hull_modelling;

int main(int argc, char** argv) {
  CLI::App app{"Writes a simulated hull or tank inspection as a ROS bag, with its ground truth."};
  hm::sim::SurveyConfig config;
  hm::common::Stopwatch watch;
  std::string scenario = "mav";
  std::string out_dir;
  double cloud_spacing = 0.05;
  bool quiet = false;
  app.add_option("--world", config.world, "hull or tank")->check(CLI::IsMember({"hull", "tank"}));
  app.add_option("--scenario", scenario, "mav, auv, leica or all")
      ->check(CLI::IsMember({"mav", "auv", "leica", "all"}));
  app.add_option("--duration", config.duration, "simulated seconds (0: the rest of the mission)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--skip", config.skip,
                 "seconds of the mission flown before the bag starts (robots and sensors)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", config.seed, "random seed");
  app.add_option("--out", out_dir, "output folder")->required();
  app.add_option("--columns", config.lidar.columns, "LiDAR columns (512, 1024, 2048)")
      ->check(CLI::IsMember({512, 1024, 2048}));
  app.add_option("--rows", config.lidar.rows, "LiDAR beams")->check(CLI::Range(1, 128));
  app.add_option("--lidar-rate", config.lidar.rate, "LiDAR sweeps per second (10 or 20)")
      ->check(CLI::IsMember({10.0, 20.0}));
  app.add_option("--cloud-spacing", cloud_spacing, "ground-truth cloud spacing, m")
      ->check(CLI::PositiveNumber);
  app.add_option("--standoff", config.mission.standoff, "MAV: distance to the hull side, m")
      ->check(CLI::PositiveNumber);
  app.add_option("--auv-standoff", config.mission.auv_standoff,
                 "AUV: distance to the shell along its normal, m")
      ->check(CLI::PositiveNumber);
  bool level_sonar = false;
  app.add_flag("--level-sonar", level_sonar,
               "AUV: keep the tilt unit level (by default it pitches to meet the shell square)");
  app.add_option("--tide", config.motion.tide_amplitude, "tide amplitude, m");
  bool calm = false;
  app.add_flag("--calm", calm,
               "a calm harbour: the moored ship rises with the tide only (no waves)");
  app.add_option("--mav-camera-rate", config.mav_camera_rate, "MAV images per second (0: none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--auv-camera-rate", config.auv_camera_rate, "AUV images per second (0: none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--marker-id", config.hull.marker_id, "AprilTag id of the reference marker")
      ->check(CLI::Range(0, 586));
  app.add_flag("--quiet", quiet, "no progress output");
  CLI11_PARSE(app, argc, argv);
  if (calm) config.motion.stopWaves();
  if (level_sonar) config.mission.auv_tilt_to_shell = false;
  config.tank.marker_id = config.hull.marker_id;
  try {
    std::vector<std::string> scenarios = {scenario};
    if (scenario == "all") {
      scenarios = {"mav", "auv", "leica"};
    }
    for (const std::string& s : scenarios) {
      config.scenario = s;
      hm::conversions::SurveyWriteOptions options;
      options.cloud_spacing = cloud_spacing;
      options.quiet = quiet;
      options.write_model = s == scenarios.front();
      const auto r = hm::conversions::writeSurvey(config, out_dir, options);
      if (s == "leica") {
        std::printf("%s: %zu scan points\n", r.export_path.c_str(), r.scan_points);
        continue;
      }
      std::printf(
          "%s: %.1f s simulated, %zu LiDAR sweeps, %zu sonar pings, %zu images, %zu "
          "ground-truth poses\n",
          r.bag_path.c_str(), r.simulated_seconds, r.sweeps, r.pings, r.images, r.poses);
    }
    std::printf("ground truth in %s/ground_truth; took %.1f s\n", out_dir.c_str(), watch.seconds());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simulate_survey: %s\n", e.what());
    return 1;
  }
  return 0;
}
