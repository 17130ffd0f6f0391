#pragma once

// The alignment hull_T_odom of a robot from its sightings of the marker bundle,
// and goals given in `hull` translated into the robot's own odometry frame.

#include <deque>
#include <string>

#include <Eigen/Geometry>

#include "hull_modelling/frames/marker_pose.h"

namespace hull_modelling {
namespace frames {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct AlignmentConfig {
  /// The robot's odometry drifts: between sightings the estimate's variance
  /// grows as a random walk at these rates (translation m, rotation rad, per
  /// square root of a second), so recent sightings count more.
  double drift_translation = 0.01;
  double drift_rotation = 0.001;
  double max_distance = 12.0;   ///< m: farther sightings are rejected
  double max_incidence = 1.22;  ///< rad (70 deg): more oblique sightings are rejected
  /// A sighting that puts the camera farther than this from where the current
  /// estimate puts it (m), or turned by more (rad), is inconsistent.
  double gate_distance = 0.25;
  double gate_angle = 0.05;
  /// After this many inconsistent sightings in a row that agree with each
  /// other, the estimate restarts from them (the odometry jumped).
  int restart_after = 3;
  /// Stamps going back by more than this (s) restart the estimate (a bag loops).
  double time_jump = 1.0;

  std::string check() const;
};

/// One sighting of the bundle: the camera's pose in the robot's odometry frame
/// at the image stamp, and the bundle's pose in the camera.
struct Sighting {
  double stamp = 0.0;
  Eigen::Isometry3d odom_T_camera = Eigen::Isometry3d::Identity();
  BundlePose pose;
};

/// hull_T_odom over the sightings: a Kalman filter on the perturbation (dt,
/// dphi) whose process noise is the odometry's drift, each sighting weighed by
/// the information of its corners (near, frontal-enough, well-conditioned views
/// count more), gated against the estimate, restarted when the odometry jumps.
class AlignmentFilter {
 public:
  enum class Verdict {
    kAccepted,
    kRestarted,  ///< accepted as the first of a new estimate
    kInvalid,    ///< the pose was not valid
    kTooFar,
    kTooOblique,
    kInconsistent,  ///< disagrees with the current estimate
  };

  explicit AlignmentFilter(const AlignmentConfig& config = AlignmentConfig());

  Verdict add(const Sighting& sighting);
  void reset();

  bool valid() const { return valid_; }
  /// The estimate of hull_T_odom (identity before the first sighting).
  const Eigen::Isometry3d& hullTOdom() const { return hull_T_odom_; }
  /// Covariance of the estimate at the last sighting, for (dt, dphi): t' = t +
  /// dt, R' = exp(dphi) R, in `hull`.
  const Matrix6d& covariance() const { return covariance_; }
  /// The covariance grown by the drift until `stamp`.
  Matrix6d covarianceAt(double stamp) const;
  /// Sightings folded into the current estimate (since the last restart).
  size_t sightings() const { return sightings_; }
  double lastStamp() const { return last_stamp_; }
  const AlignmentConfig& config() const { return config_; }

  /// hull_T_odom of one sighting and its information for (dt, dphi) in `hull`.
  static Eigen::Isometry3d sightingAlignment(const Sighting& s, Matrix6d* information);

 private:
  /// Folds a sighting into the estimate (a Kalman update on the perturbation).
  void update(const Sighting& s);
  bool consistent(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                  const Eigen::Isometry3d& odom_T_camera) const;

  AlignmentConfig config_;
  std::deque<Sighting> rejected_;  ///< the inconsistent sightings in a row
  bool valid_ = false;
  size_t sightings_ = 0;
  double last_stamp_ = 0.0;
  Eigen::Isometry3d hull_T_odom_ = Eigen::Isometry3d::Identity();
  Matrix6d covariance_ = Matrix6d::Identity();
};

const char* verdictName(AlignmentFilter::Verdict v);

/// A pose given in `hull` expressed in the robot's odometry frame: odom_T_hull * hull_T_pose.
inline Eigen::Isometry3d hullToOdom(const Eigen::Isometry3d& hull_T_odom,
                                    const Eigen::Isometry3d& hull_T_pose) {
  return hull_T_odom.inverse() * hull_T_pose;
}

}  // namespace frames
}  // namespace hull_modelling
