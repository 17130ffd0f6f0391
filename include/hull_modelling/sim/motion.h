#pragma once

// Robot motion for the simulated surveys: smooth waypoint trajectories, the
// missions the MAV and the AUV fly, and the drift of each robot's odometry.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/sim/world.h"

namespace hull_modelling {
namespace sim {

struct Waypoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double yaw = 0.0;   ///< rad, about z
  double hold = 0.0;  ///< s spent still at the waypoint after reaching it
  /// rad, pitch of the robot's tilt unit (its sensors' mount; positive: down),
  /// reached with the position
  double tilt = 0.0;
};

/// Kinematic state of the body at a time.
struct BodyState {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< earth_T_base
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();      ///< in earth
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();  ///< in earth
  double yaw_rate = 0.0;
  double tilt = 0.0;  ///< rad, of the tilt unit (Waypoint::tilt)
};

/// Rest-to-rest minimum-jerk segments through the waypoints: position and yaw
/// start and stop with zero velocity and acceleration at each waypoint, and no
/// segment exceeds the speed and yaw-rate limits.
class WaypointTrajectory {
 public:
  struct Limits {
    double max_speed = 2.0;     ///< m/s
    double max_yaw_rate = 0.5;  ///< rad/s
    double min_segment = 1.0;   ///< s
    /// Tilt the body with the horizontal acceleration as a multirotor does.
    bool tilt_with_acceleration = false;
  };

  WaypointTrajectory() = default;
  /// Throws std::invalid_argument for fewer than one waypoint or bad limits.
  WaypointTrajectory(std::vector<Waypoint> waypoints, const Limits& limits, double start_time);

  double startTime() const { return start_; }
  double endTime() const { return end_; }
  BodyState state(double t) const;  ///< clamped to [startTime(), endTime()]

 private:
  struct Segment {
    double t0, t1;
    Waypoint from, to;
  };
  std::vector<Segment> segments_;
  Limits limits_;
  double start_ = 0.0, end_ = 0.0;
};

struct MissionConfig {
  double standoff = 8.0;                          ///< MAV: distance to the hull side, m
  std::vector<double> heights = {2.0, 4.5, 7.0};  ///< MAV: pass heights above the water, m
  double auv_standoff = 1.0;                      ///< AUV: distance to the shell, m
  std::vector<double> depths = {1.5, 3.0};        ///< AUV: pass depths below the water, m
  double max_speed = 2.0;                         ///< MAV, m/s
  double auv_max_speed = 0.5;                     ///< m/s
  /// AUV: pitch its tilt unit (sonar and camera) at each waypoint to look along
  /// the shell's normal, as hull-inspection vehicles do; false: keep it level.
  bool auv_tilt_to_shell = true;
  /// MAV: right after take-off, a look at the reference marker from this far
  /// (m, horizontally), this far round from its normal (rad), at `marker_look_rise`
  /// m above it, held for `marker_look_hold` s; a distance of 0 skips it.
  double marker_look_distance = 5.0;
  double marker_look_angle = 0.7;
  double marker_look_rise = 1.5;
  double marker_look_hold = 3.0;
};

/// The MAV's look at the reference marker (MissionConfig::marker_look_*), turned
/// towards `from` (the side the MAV arrives from), facing the marker.
Waypoint markerLook(const World& world, const MissionConfig& mission, const Eigen::Vector3d& from);

/// The MAV's mission in `earth`: take off from the ground, climb, look at the
/// reference marker, fly raster passes along the whole structure at the given
/// heights facing it, and land.
WaypointTrajectory mavMission(const World& world, const HullWorldConfig& hull,
                              const TankWorldConfig& tank, const MissionConfig& mission,
                              double start_time);
/// The AUV's mission in `earth`: on the ship, passes along the submerged
/// starboard side at a constant distance from the shell (along its normal, with
/// the tilt unit pitched to face it, see MissionConfig::auv_tilt_to_shell); in a flooded tank,
/// circles along the inner wall at the standoff (its flats, see makeTankWorld),
/// facing it, once round at each depth, alternately anticlockwise and clockwise.
/// The tilt unit sits `tilt_pivot_ahead` m ahead of the body's origin.
/// Throws std::invalid_argument without water, or when the depths leave the water
/// or, in the tank, reach its floor.
WaypointTrajectory auvMission(const World& world, const HullWorldConfig& hull,
                              const TankWorldConfig& tank, const MissionConfig& mission,
                              double start_time, double tilt_pivot_ahead = 0.0);

/// Drift of a robot's odometry: odom_T_base as reported = drift(t) * odom_T_base
/// as true, where drift is a random walk in x, y, z and yaw. Deterministic for a seed.
struct DriftConfig {
  double translation_walk = 0.01;                              ///< m / sqrt(s)
  double vertical_walk = 0.003;                                ///< m / sqrt(s)
  double yaw_walk = 0.001;                                     ///< rad / sqrt(s)
  Eigen::Vector3d bias = Eigen::Vector3d(0.002, -0.001, 0.0);  ///< m/s, steady part
};

class DriftModel {
 public:
  DriftModel(const DriftConfig& config, double start_time, double end_time, uint32_t seed);
  /// The drift transform at time t (identity at the start time).
  Eigen::Isometry3d at(double t) const;

 private:
  DriftConfig config_;
  double start_;
  double step_ = 0.1;
  std::vector<Eigen::Vector4d> walk_;  // x, y, z, yaw at start + k * step
};

}  // namespace sim
}  // namespace hull_modelling
