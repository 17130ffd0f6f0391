#pragma once

// A complete simulated inspection: the world, the robots' missions, their sensors
// and odometry, run in time order and handed to a sink (the simulate_survey tool
// writes them into a bag).

#include <cstdint>
#include <functional>
#include <string>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/sim/camera.h"
#include "hull_modelling/sim/leica_survey.h"
#include "hull_modelling/sim/lidar.h"
#include "hull_modelling/sim/motion.h"
#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sim/world.h"

namespace hull_modelling {
namespace sim {

struct RobotConfig {
  std::string name;  ///< frame prefix: <name>/odom, <name>/base_link, ...
  DriftConfig drift;
  double odometry_rate = 50.0;  ///< Hz, odom -> base_link and ground truth
};

/// base_link_T_camera_optical for a camera looking along the body's +x.
Eigen::Isometry3d forwardOpticalMount(const Eigen::Vector3d& position);

struct SurveyConfig {
  std::string world = "hull";    ///< hull | tank
  std::string scenario = "mav";  ///< mav | auv
  double duration = 0.0;         ///< s of simulated time; 0 = the rest of the mission
  double skip = 0.0;             ///< s of the mission flown before the first message
  uint32_t seed = 1;
  double start_time = 1000.0;  ///< stamp of the first message, s

  HullWorldConfig hull;
  TankWorldConfig tank;
  VesselMotionConfig motion;
  MissionConfig mission;
  LidarConfig lidar;

  RobotConfig mav{"mav", DriftConfig(), 50.0};
  RobotConfig auv{"auv", DriftConfig(), 50.0};
  /// Sensor mounting on each robot (base_link_T_sensor).
  Eigen::Isometry3d mav_T_lidar = Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 0.12));

  SonarConfig sonar;
  /// The AUV's sonar with its tilt unit level. The unit (frame <robot>/sonar_tilt,
  /// body axes, at the sonar) pitches the sonar and the camera about the body's
  /// y axis (WaypointTrajectory's tilt, positive down).
  Eigen::Isometry3d auv_T_sonar = sonarMount(Eigen::Vector3d(0.45, 0.0, 0.0));

  /// Cameras: the MAV's looks ahead (the MAV faces the hull on its passes); the
  /// AUV's sits above its sonar on the tilt unit, aligned with it,
  /// `auv_camera_offset` higher (with the unit level).
  CameraConfig mav_camera = defaultCamera(false);
  CameraConfig auv_camera = defaultCamera(true);
  double mav_camera_rate = 1.0;  ///< images per second
  double auv_camera_rate = 5.0;
  Eigen::Isometry3d mav_T_camera = forwardOpticalMount(Eigen::Vector3d(0.15, 0.0, -0.05));
  double auv_camera_offset = 0.15;  ///< m above the sonar

  LeicaSurveyConfig leica;

  static CameraConfig defaultCamera(bool underwater);
  /// base_link_T_sonar_tilt: the AUV's tilt unit at a pitch (rad, positive down).
  Eigen::Isometry3d auvTTilt(double tilt) const;
  /// sonar_tilt_T_sonar and sonar_tilt_T_camera_optical: the sensors on the unit.
  Eigen::Isometry3d tiltTSonar() const;
  Eigen::Isometry3d tiltTCamera() const;
  /// base_link_T_sonar and base_link_T_camera_optical of the AUV at a tilt.
  Eigen::Isometry3d auvTSonar(double tilt = 0.0) const;
  Eigen::Isometry3d auvTCamera(double tilt = 0.0) const;

  /// base_link_T_sonar for a sonar looking along the body's +x (sonar axes: z
  /// forward, x up, y right).
  static Eigen::Isometry3d sonarMount(const Eigen::Vector3d& position);
};

/// The world a configuration names: for the AUV scenario the tank is flooded
/// to TankWorldConfig::auv_fill_level. Throws std::invalid_argument for an unknown one.
World makeWorld(const SurveyConfig& config);

/// Receives the survey's data in time order. Stamps are absolute seconds.
class SurveySink {
 public:
  virtual ~SurveySink() = default;
  /// A sweep from `robot`'s LiDAR (frame <robot>/os_sensor), stamped at its start.
  virtual void lidarSweep(const std::string& robot, const common::PointCloud& sweep) = 0;
  /// The robot's own (drifting) odometry, odom_T_base.
  virtual void odometry(const std::string& robot, double stamp,
                        const Eigen::Isometry3d& odom_T_base) = 0;
  /// The true pose hull_T_base.
  virtual void groundTruth(const std::string& robot, double stamp,
                           const Eigen::Isometry3d& hull_T_base) = 0;
  /// The AUV's tilt unit, base_link_T_sonar_tilt (SurveyConfig::auvTTilt), with
  /// each odometry message.
  virtual void tiltUnit(const std::string& robot, double stamp,
                        const Eigen::Isometry3d& base_T_tilt) {
    (void)robot;
    (void)stamp;
    (void)base_T_tilt;
  }
  /// An image of `robot`'s camera (frame <robot>/camera_optical).
  virtual void cameraImage(const std::string& robot, double stamp, const CameraImage& image) {
    (void)robot;
    (void)stamp;
    (void)image;
  }
  /// A ping of `robot`'s sonar (frame <robot>/sonar).
  virtual void sonarPing(const std::string& robot, double stamp, const SonarPing& ping) {
    (void)robot;
    (void)stamp;
    (void)ping;
  }
};

/// Runs the scenario. `progress(done, total)` is called with simulated seconds.
/// Throws std::invalid_argument for a configuration that cannot be simulated.
class SurveySimulator {
 public:
  explicit SurveySimulator(const SurveyConfig& config);
  ~SurveySimulator();

  const World& world() const { return world_; }
  const SurveyConfig& config() const { return config_; }
  double startTime() const { return config_.start_time; }
  double endTime() const { return end_; }
  /// The trajectory of the scenario's robot in `earth`.
  const WaypointTrajectory& trajectory() const { return trajectory_; }
  /// earth_T_odom of the robot (its start pose, levelled).
  const Eigen::Isometry3d& earthTOdom() const { return earth_T_odom_; }

  void run(SurveySink& sink, const std::function<void(double, double)>& progress = nullptr);

 private:
  SurveyConfig config_;
  World world_;
  WaypointTrajectory trajectory_;
  Eigen::Isometry3d earth_T_odom_ = Eigen::Isometry3d::Identity();
  double end_ = 0.0;
};

}  // namespace sim
}  // namespace hull_modelling
