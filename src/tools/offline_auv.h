#pragma once

// offline_model --pipeline auv: the monocular visual odometry of an AUV bag's
// camera and the sonar's scale for it (the same MonoOdometry and
// SonarCameraScale as the mono_odometry and sonar_camera_scale nodes), in
// message order, beside the sonar pipeline's inspection map.

#include <string>

#include <CLI/CLI.hpp>

#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/fusion/sonar_camera_scale.h"
#include "offline_sonar.h"

namespace hull_modelling {
namespace tools {

struct AuvOfflineOptions {
  std::string image_topic, camera_info_topic;
  fusion::MonoOdometryConfig odometry;
  fusion::SonarCameraScaleConfig scale;  ///< its detector: the sonar options'
  double aperture_deg = 20.0;            ///< the scale's vertical aperture, deg
  SonarOfflineOptions sonar;             ///< the bag, the output, the sonar map
};

/// The odometry's and the scale's options (the nodes' parameters, in kebab-case).
void addAuvOptions(CLI::App& app, AuvOfflineOptions* options);

/// Writes OUT/vo_trajectory.tum (the camera, up to scale), OUT/metric_trajectory.tum
/// (scaled), OUT/scale.csv and OUT/auv_summary.json, then the sonar pipeline's
/// files (runSonar); prints a summary. Throws std::runtime_error with a one-line
/// reason.
int runAuv(AuvOfflineOptions options);

}  // namespace tools
}  // namespace hull_modelling
