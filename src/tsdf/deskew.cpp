#include "hull_modelling/tsdf/deskew.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace tsdf {

SensorPoseFunction trajectoryPoseFunction(const common::Trajectory& trajectory,
                                          const Eigen::Isometry3d& base_T_sensor, double slack) {
  return [trajectory, base_T_sensor, slack](double t) -> Eigen::Isometry3d {
    const std::optional<common::StampedPose> pose = trajectory.at(t, slack);
    if (!pose) {
      std::ostringstream msg;
      msg.precision(15);
      msg << "no pose at t = " << t << " s: the trajectory ";
      if (trajectory.empty()) {
        msg << "is empty";
      } else {
        msg << "covers [" << trajectory.startTime() << ", " << trajectory.endTime() << "]";
      }
      throw common::Error(msg.str());
    }
    return pose->transform() * base_T_sensor;
  };
}

SweepPoses::SweepPoses(const common::PointCloud& sweep, const SensorPoseFunction& world_T_sensor_at)
    : sweep_(sweep), pose_at_(world_T_sensor_at) {
  if (!sweep.time.empty() && sweep.time.size() != sweep.size()) {
    throw common::FormatError("sweep: " + std::to_string(sweep.time.size()) + " times for " +
                              std::to_string(sweep.size()) + " points");
  }
  at_stamp_ = pose_at_(sweep.stamp);
  at_stamp_f_ = at_stamp_.cast<float>();
  if (!sweep.time.empty()) {
    // One slot per column: in an organized sweep a column shares one firing time.
    const size_t columns = sweep.width > 0 ? sweep.width : sweep.size();
    cached_time_.assign(columns, std::numeric_limits<double>::quiet_NaN());
    cached_pose_.resize(columns);
  }
}

const Eigen::Isometry3f& SweepPoses::at(size_t i) {
  if (sweep_.time.empty()) return at_stamp_f_;
  const double t = sweep_.time[i];
  const size_t slot = i % cached_time_.size();
  if (!(cached_time_[slot] == t)) {
    cached_pose_[slot] = pose_at_(sweep_.stamp + t).cast<float>();
    cached_time_[slot] = t;
  }
  return cached_pose_[slot];
}

common::PointCloud deskewSweep(const common::PointCloud& sweep,
                               const SensorPoseFunction& world_T_sensor_at) {
  common::PointCloud out = sweep;
  if (sweep.time.empty()) return out;
  SweepPoses poses(sweep, world_T_sensor_at);
  const Eigen::Isometry3f stamp_T_world = poses.atStamp().inverse().cast<float>();
  for (size_t i = 0; i < sweep.size(); ++i) {
    if (!sweep.isValid(i)) continue;
    out.points[i] = stamp_T_world * (poses.at(i) * sweep.points[i]);
  }
  return out;
}

std::vector<WorldReturn> sweepInWorld(const common::PointCloud& sweep,
                                      const SensorPoseFunction& world_T_sensor_at, float min_range,
                                      float max_range) {
  SweepPoses poses(sweep, world_T_sensor_at);
  std::vector<WorldReturn> out;
  out.reserve(sweep.size());
  for (size_t i = 0; i < sweep.size(); ++i) {
    if (!sweep.isValid(i)) continue;
    const float range = sweep.points[i].norm();
    if (range < min_range || range > max_range) continue;
    out.push_back(WorldReturn{poses.at(i) * sweep.points[i], range});
  }
  return out;
}

}  // namespace tsdf
}  // namespace hull_modelling
