#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace hull_modelling {
namespace common {

/// A pose (parent <- child) at a time in seconds.
struct StampedPose {
  double stamp = 0.0;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();

  Eigen::Isometry3d transform() const;
  static StampedPose fromTransform(double stamp, const Eigen::Isometry3d& t);
};

/// Linear interpolation of the translation and slerp of the rotation; s in [0, 1].
StampedPose interpolate(const StampedPose& a, const StampedPose& b, double s);

/// A finite pose whose linear part is a rotation (within 1e-6).
inline bool isRigid(const Eigen::Isometry3d& pose) {
  if (!pose.matrix().allFinite()) return false;
  const Eigen::Matrix3d r = pose.linear();
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() < 1e-6 && r.determinant() > 0;
}

/// Poses ordered by time.
class Trajectory {
 public:
  Trajectory() = default;
  /// Throws FormatError unless the stamps are strictly increasing.
  explicit Trajectory(std::vector<StampedPose> poses);

  /// Appends a pose; throws FormatError unless it is later than the last one.
  void push_back(const StampedPose& pose);

  const std::vector<StampedPose>& poses() const { return poses_; }
  size_t size() const { return poses_.size(); }
  bool empty() const { return poses_.empty(); }
  double startTime() const { return poses_.front().stamp; }
  double endTime() const { return poses_.back().stamp; }

  /// The pose at time t, interpolated between its neighbours; nullopt outside
  /// [startTime(), endTime()] (a tolerance of `slack` seconds is allowed at the ends).
  std::optional<StampedPose> at(double t, double slack = 0.0) const;

 private:
  std::vector<StampedPose> poses_;
};

/// Reads a TUM trajectory ("t x y z qx qy qz qw" per line; '#' comments and blank
/// lines are skipped). Throws IoError, or FormatError with the line number.
Trajectory readTum(const std::string& path);
/// Writes it atomically with nanosecond stamps and normalised quaternions.
void writeTum(const std::string& path, const Trajectory& trajectory);

}  // namespace common
}  // namespace hull_modelling
