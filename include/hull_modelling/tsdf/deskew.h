#pragma once

// Motion compensation of LiDAR sweeps. A spinning LiDAR fires its columns one
// after the other during the sweep; each point is measured in the sensor frame of
// its own firing time (stamp + time[i]). Deskewing moves every point into the
// sensor frame at the sweep's stamp, with the sensor pose interpolated at its time.

#include <functional>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/trajectory.h"

namespace hull_modelling {
namespace tsdf {

/// world_T_sensor(t) for an absolute time t, s.
using SensorPoseFunction = std::function<Eigen::Isometry3d(double)>;

/// world_T_sensor(t) = world_T_base(t) * base_T_sensor with world_T_base
/// interpolated in `trajectory`; throws common::Error for a time outside the
/// trajectory by more than `slack` seconds. The trajectory is copied.
SensorPoseFunction trajectoryPoseFunction(const common::Trajectory& trajectory,
                                          const Eigen::Isometry3d& base_T_sensor,
                                          double slack = 0.0);

/// Evaluates a pose function per point of a sweep, calling it once per distinct
/// time of a column (points of an organized sweep that share the time of the
/// point above them reuse its pose).
class SweepPoses {
 public:
  /// Throws common::FormatError when the time attribute is neither empty nor one
  /// value per point.
  SweepPoses(const common::PointCloud& sweep, const SensorPoseFunction& world_T_sensor_at);

  /// world_T_sensor at the time of point i (float, for speed).
  const Eigen::Isometry3f& at(size_t i);
  /// world_T_sensor at the stamp.
  const Eigen::Isometry3d& atStamp() const { return at_stamp_; }

 private:
  const common::PointCloud& sweep_;
  const SensorPoseFunction& pose_at_;
  Eigen::Isometry3d at_stamp_;
  Eigen::Isometry3f at_stamp_f_;
  std::vector<double> cached_time_;  ///< per column; NaN when empty
  std::vector<Eigen::Isometry3f, Eigen::aligned_allocator<Eigen::Isometry3f>> cached_pose_;
};

/// A copy of the sweep with every valid point moved into the sensor frame at the
/// stamp: p' = world_T_sensor(stamp)^-1 * world_T_sensor(stamp + time[i]) * p.
/// Invalid points and every attribute are kept as they are; a sweep without a
/// time attribute is returned unchanged. Throws common::FormatError when the time
/// attribute has the wrong size.
common::PointCloud deskewSweep(const common::PointCloud& sweep,
                               const SensorPoseFunction& world_T_sensor_at);

/// A return of a sweep in the world frame and its range from the sensor.
struct WorldReturn {
  Eigen::Vector3f point;
  float range;
};

/// The sweep's valid points with a range in [min_range, max_range], each placed
/// in the world frame with the pose at its own time. Throws as SweepPoses does.
std::vector<WorldReturn> sweepInWorld(const common::PointCloud& sweep,
                                      const SensorPoseFunction& world_T_sensor_at, float min_range,
                                      float max_range);

}  // namespace tsdf
}  // namespace hull_modelling
