#pragma once

// Writes a simulated survey as a ROS bag plus its ground-truth folder.

#include <string>

#include <hull_modelling/ProjectedSonarImage.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "hull_modelling/sim/survey.h"

namespace hull_modelling {
namespace conversions {

struct SurveyWriteOptions {
  double cloud_spacing = 0.05;  ///< ground-truth cloud spacing, m
  bool quiet = false;           ///< no progress on stderr
  /// Write the structure's mesh and cloud and the JSON files. They do not depend
  /// on the scenario: a run of several scenarios writes them once.
  bool write_model = true;
};

struct SurveyWriteResult {
  std::string bag_path;
  double simulated_seconds = 0.0;
  size_t sweeps = 0;
  size_t pings = 0;
  size_t images = 0;
  std::string export_path;  ///< leica scenario: the XML export
  size_t scan_points = 0;   ///< leica scenario
  size_t poses = 0;
};

/// The messages of the survey's bag: a ping in `<robot>/sonar`, an image in
/// `<robot>/camera_optical`, and a camera's CameraInfo (without header).
hull_modelling::ProjectedSonarImage sonarPingMsg(const std::string& robot, double stamp,
                                                 const sim::SonarPing& ping);
sensor_msgs::Image cameraImageMsg(const std::string& robot, double stamp,
                                  const sim::CameraImage& image);
sensor_msgs::CameraInfo cameraInfo(const sim::CameraConfig& camera);

/// Runs the scenario and writes OUT/<scenario>.bag (time-ordered: /tf_static,
/// /tf with <robot>/odom -> <robot>/base_link, /<robot>/ground_truth/pose in
/// `hull`, /ouster/points for the MAV, /<robot>/sonar/image for the AUV,
/// /<robot>/camera/image_raw and camera_info for both) and
/// OUT/ground_truth/ (mesh.ply, cloud.ply,
/// <robot>.tum in `hull`, <robot>_odom.tum, extrinsics.json, parameters.json).
/// The leica scenario writes OUT/leica/survey.xml with its SDB scan files instead
/// of a bag. Every file is written under a temporary name and renamed when complete.
/// Throws std::exception with the reason on failure.
SurveyWriteResult writeSurvey(const sim::SurveyConfig& config, const std::string& out_dir,
                              const SurveyWriteOptions& options = SurveyWriteOptions());

}  // namespace conversions
}  // namespace hull_modelling
