#pragma once

// A simulated AUV survey kept in memory, as the benches and tests use it: the
// sonar pings and camera images with their stamps, the true base_link poses in
// `hull`, and the tilt unit, which give the true sonar and camera poses.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/frames/camera_model.h"
#include "hull_modelling/sim/survey.h"

namespace hull_modelling {
namespace sim {

class AuvRecording : public SurveySink {
 public:
  /// Runs the AUV survey of `config` (its scenario is set to auv).
  explicit AuvRecording(SurveyConfig config) : config_(std::move(config)) {
    config_.scenario = "auv";
    SurveySimulator simulator(config_);
    simulator.run(*this);
  }

  void lidarSweep(const std::string&, const common::PointCloud&) override {}
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double stamp,
                   const Eigen::Isometry3d& hull_T_base) override {
    truth.push_back(common::StampedPose::fromTransform(stamp, hull_T_base));
  }
  void tiltUnit(const std::string&, double stamp, const Eigen::Isometry3d& base_T_tilt) override {
    tilt.push_back(common::StampedPose::fromTransform(stamp, base_T_tilt));
  }
  void sonarPing(const std::string&, double stamp, const SonarPing& ping) override {
    pings.emplace_back(stamp, ping);
  }
  void cameraImage(const std::string&, double stamp, const CameraImage& image) override {
    images.emplace_back(stamp, image);
  }

  const SurveyConfig& config() const { return config_; }

  /// The AUV camera's model (the simulator renders without lens distortion).
  frames::CameraModel cameraModel() const { return config_.auv_camera.model(); }

  /// An image as the odometry reads it (mono8).
  static frames::GrayImage gray(const CameraImage& image) {
    frames::GrayImage g;
    g.width = static_cast<int>(image.width);
    g.height = static_cast<int>(image.height);
    g.data = image.data;
    return g;
  }

  /// hull_T_sonar and hull_T_camera_optical at a stamp of the survey; nullopt
  /// outside it.
  std::optional<Eigen::Isometry3d> hullTSonar(double stamp) const {
    return onTiltUnit(stamp, config_.tiltTSonar());
  }
  std::optional<Eigen::Isometry3d> hullTCamera(double stamp) const {
    return onTiltUnit(stamp, config_.tiltTCamera());
  }

  std::vector<std::pair<double, SonarPing>> pings;
  std::vector<std::pair<double, CameraImage>> images;
  common::Trajectory truth, tilt;

 private:
  std::optional<Eigen::Isometry3d> onTiltUnit(double stamp, const Eigen::Isometry3d& tilt_T) const {
    const std::optional<common::StampedPose> base = truth.at(stamp, 0.05);
    const std::optional<common::StampedPose> t = tilt.at(stamp, 0.05);
    if (!base || !t) return std::nullopt;
    return base->transform() * t->transform() * tilt_T;
  }

  SurveyConfig config_;
};

}  // namespace sim
}  // namespace hull_modelling
