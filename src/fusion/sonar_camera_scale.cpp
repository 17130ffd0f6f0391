#include "hull_modelling/fusion/sonar_camera_scale.h"

#include <cmath>
#include <stdexcept>

namespace hull_modelling {
namespace fusion {

void SonarCameraScaleConfig::validate() const {
  estimator.validate();
  if (!(vertical_aperture > 0 && vertical_aperture < M_PI)) {
    throw std::invalid_argument("sonar-camera scale: vertical_aperture must be in (0, pi)");
  }
  if (!(max_pixels > 0))
    throw std::invalid_argument("sonar-camera scale: max_pixels must be positive");
  if (!(max_extrapolation >= 0)) {
    throw std::invalid_argument("sonar-camera scale: max_extrapolation must not be negative");
  }
}

SonarCameraScale::SonarCameraScale(const frames::CameraModel& camera,
                                   const Eigen::Isometry3d& camera_T_sonar,
                                   const SonarCameraScaleConfig& config)
    : config_(config),
      camera_(camera),
      projector_(camera, camera_T_sonar, config.vertical_aperture),
      detector_(config.detector),
      estimator_(config.estimator) {
  config_.validate();
}

void SonarCameraScale::reset() {
  estimator_.reset();
  frames_.clear();
  points_.clear();
}

void SonarCameraScale::addFrame(double stamp, const MonoFrame& frame) {
  if (!frame.has_pose) return;
  if (frame.map_id != map_id_ || (!frames_.empty() && stamp <= frames_.back().stamp)) {
    // A new map (or time went back): the old frames and their scale are gone;
    // the estimator restarts its window at the first ping of the new map.
    frames_.clear();
    map_id_ = frame.map_id;
  }
  frames_.push_back(common::StampedPose::fromTransform(stamp, frame.world_T_camera));
  while (frames_.size() > 3) frames_.pop_front();
  points_.clear();
  points_.reserve(frame.features.size());
  for (const TrackedFeature& f : frame.features) points_.push_back(frame.world_T_camera * f.point);
}

std::optional<Eigen::Isometry3d> SonarCameraScale::cameraAt(double stamp) const {
  if (frames_.empty()) return std::nullopt;
  const common::StampedPose& last = frames_.back();
  if (stamp > last.stamp) {
    if (stamp - last.stamp > config_.max_extrapolation) return std::nullopt;
    if (frames_.size() < 2) {
      return stamp - last.stamp < 1e-6 ? std::optional(last.transform()) : std::nullopt;
    }
    // Ahead of the last frame along the motion since the one before.
    const common::StampedPose& prev = frames_[frames_.size() - 2];
    const double f = (stamp - prev.stamp) / (last.stamp - prev.stamp);
    const Eigen::Isometry3d step = prev.transform().inverse() * last.transform();
    const Eigen::AngleAxisd r(step.linear());
    Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
    scaled.linear() = Eigen::AngleAxisd(r.angle() * f, r.axis()).toRotationMatrix();
    scaled.translation() = f * step.translation();
    return prev.transform() * scaled;
  }
  for (size_t i = frames_.size(); i-- > 1;) {
    const common::StampedPose& a = frames_[i - 1];
    const common::StampedPose& b = frames_[i];
    if (stamp >= a.stamp && stamp <= b.stamp) {
      return common::interpolate(a, b, (stamp - a.stamp) / (b.stamp - a.stamp)).transform();
    }
  }
  if (frames_.front().stamp - stamp <= 1e-6) return frames_.front().transform();
  return std::nullopt;
}

ScaleUpdate SonarCameraScale::addPing(
    const sonar::Ping& ping, const std::function<void(std::vector<AcousticReturn>*)>& mutate) {
  ScaleUpdate u;
  const std::vector<sonar::BeamReturn> found = detector_.detect(ping);
  u.returns = found.size();
  const std::optional<Eigen::Isometry3d> w_T_c = cameraAt(ping.stamp);
  if (!w_T_c || points_.empty()) {
    u.estimate = estimator_.update(ping.stamp, {}, map_id_);
    return u;
  }
  u.used = true;
  std::vector<AcousticReturn> returns;
  returns.reserve(found.size());
  for (const sonar::BeamReturn& r : found) {
    returns.push_back(AcousticReturn{ping.beam_directions[r.beam].cast<double>(), r.range});
  }
  if (mutate) mutate(&returns);
  // The features where the camera was at the ping.
  const Eigen::Isometry3d c_T_w = w_T_c->inverse();
  std::vector<Feature> features;
  features.reserve(points_.size());
  for (const Eigen::Vector3d& x : points_) {
    const Eigen::Vector3d p = c_T_w * x;
    if (!(p.z() > 0)) continue;
    features.push_back(Feature{p, camera_.project(p)});
  }
  const std::vector<Match> matches =
      matchReturns(projector_, returns, features, config_.max_pixels);
  u.matches = matches.size();
  std::vector<double> ratios;
  ratios.reserve(matches.size());
  for (const Match& m : matches) ratios.push_back(m.ratio);
  u.estimate = estimator_.update(ping.stamp, ratios, map_id_);
  return u;
}

std::optional<Eigen::Isometry3d> SonarCameraScale::metricPose() const {
  const ScaleEstimate& e = estimator_.estimate();
  if (frames_.empty() || !e.valid) return std::nullopt;
  Eigen::Isometry3d t = frames_.back().transform();
  t.translation() *= e.scale;
  return t;
}

}  // namespace fusion
}  // namespace hull_modelling
