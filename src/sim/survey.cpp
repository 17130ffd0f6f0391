#include "hull_modelling/sim/survey.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include "hull_modelling/sim/ray_caster.h"

namespace hull_modelling {
namespace sim {

Eigen::Isometry3d forwardOpticalMount(const Eigen::Vector3d& position) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  // Optical axes in the body frame: x right = -y, y down = -z, z forward = +x.
  t.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  t.translation() = position;
  return t;
}

Eigen::Isometry3d SurveyConfig::sonarMount(const Eigen::Vector3d& position) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  // Sonar axes in the body frame: x up = +z, y right = -y, z forward = +x.
  t.linear() << 0, 0, 1, 0, -1, 0, 1, 0, 0;
  t.translation() = position;
  return t;
}

CameraConfig SurveyConfig::defaultCamera(bool underwater) {
  CameraConfig c;
  c.encoding = underwater ? "mono8" : "rgb8";
  c.underwater = underwater;
  // The AUV's camera is about half a metre from the shell: a dimmer lamp keeps
  // the texture from saturating.
  if (underwater) c.lamp_power = 1.2;
  c.threads = 2;
  return c;
}

Eigen::Isometry3d SurveyConfig::auvTTilt(double tilt) const {
  return Eigen::Translation3d(auv_T_sonar.translation()) *
         Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY());
}

Eigen::Isometry3d SurveyConfig::tiltTSonar() const { return auvTTilt(0.0).inverse() * auv_T_sonar; }

Eigen::Isometry3d SurveyConfig::tiltTCamera() const {
  return auvTTilt(0.0).inverse() *
         forwardOpticalMount(auv_T_sonar.translation() + Eigen::Vector3d(0, 0, auv_camera_offset));
}

Eigen::Isometry3d SurveyConfig::auvTSonar(double tilt) const {
  return auvTTilt(tilt) * tiltTSonar();
}

Eigen::Isometry3d SurveyConfig::auvTCamera(double tilt) const {
  return auvTTilt(tilt) * tiltTCamera();
}

World makeWorld(const SurveyConfig& config) {
  if (config.world == "hull") return makeHullWorld(config.hull);
  if (config.world == "tank") {
    // The AUV's tank is flooded, everyone else's has `fill_level` (dry by default).
    TankWorldConfig tank = config.tank;
    if (config.scenario == "auv") tank.fill_level = tank.auv_fill_level;
    return makeTankWorld(tank);
  }
  throw std::invalid_argument("unknown world '" + config.world + "' (expected hull or tank)");
}

SurveySimulator::SurveySimulator(const SurveyConfig& config) : config_(config) {
  world_ = makeWorld(config);
  if (!(config.skip >= 0) || !std::isfinite(config.skip)) {
    throw std::invalid_argument("skip must be a non-negative number of seconds");
  }
  // The mission starts `skip` before the first message.
  const double mission_start = config.start_time - config.skip;
  if (config.scenario == "mav") {
    trajectory_ = mavMission(world_, config.hull, config.tank, config.mission, mission_start);
  } else if (config.scenario == "auv") {
    trajectory_ = auvMission(world_, config.hull, config.tank, config.mission, mission_start,
                             config.auv_T_sonar.translation().x());
  } else {
    throw std::invalid_argument("unknown scenario '" + config.scenario + "' (expected mav or auv)");
  }
  if (config.duration < 0 || !std::isfinite(config.duration)) {
    throw std::invalid_argument("duration must be a non-negative number of seconds");
  }
  if (trajectory_.endTime() <= config.start_time) {
    throw std::invalid_argument("skip (" + std::to_string(config.skip) +
                                " s) is not shorter than the mission (" +
                                std::to_string(trajectory_.endTime() - mission_start) + " s)");
  }
  end_ = config.duration > 0 ? std::min(trajectory_.endTime(), config.start_time + config.duration)
                             : trajectory_.endTime();
  // The odometry frame starts at the robot's first pose, levelled.
  const Eigen::Isometry3d start = trajectory_.state(config.start_time).pose;
  const Eigen::Matrix3d r = start.linear();
  earth_T_odom_ = Eigen::Isometry3d::Identity();
  earth_T_odom_.linear() =
      Eigen::AngleAxisd(std::atan2(r(1, 0), r(0, 0)), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  earth_T_odom_.translation() = start.translation();
}

SurveySimulator::~SurveySimulator() = default;

void SurveySimulator::run(SurveySink& sink, const std::function<void(double, double)>& progress) {
  const SurveyConfig& c = config_;
  const bool mav = c.scenario == "mav";
  const RobotConfig& robot = mav ? c.mav : c.auv;
  const double t0 = c.start_time;
  RayCaster caster(world_);
  const DriftModel drift(robot.drift, t0, end_, c.seed * 7919u + 11u);
  const bool lidar_on = mav;
  LidarSimulator lidar(caster, c.lidar);
  const bool sonar_on = c.scenario == "auv";
  std::unique_ptr<SonarSimulator> sonar;
  if (sonar_on) sonar = std::make_unique<SonarSimulator>(caster, c.sonar);
  const CameraConfig& camera_config = mav ? c.mav_camera : c.auv_camera;
  const double camera_rate = mav ? c.mav_camera_rate : c.auv_camera_rate;
  std::unique_ptr<CameraRenderer> camera;
  if (camera_rate > 0) camera = std::make_unique<CameraRenderer>(caster, camera_config);

  auto bodyPose = [&](double t) { return trajectory_.state(t).pose; };
  auto cameraPose = [&](double t) {
    const BodyState b = trajectory_.state(t);
    return b.pose * (mav ? c.mav_T_camera : c.auvTCamera(b.tilt));
  };
  auto sonarPose = [&](double t) {
    const BodyState b = trajectory_.state(t);
    return b.pose * c.auvTSonar(b.tilt);
  };
  const double sweep_period = 1.0 / c.lidar.rate;
  const double odom_period = 1.0 / robot.odometry_rate;
  // Event streams, each with its next stamp; the earliest goes first.
  double next_sweep = lidar_on ? t0 : std::numeric_limits<double>::infinity();
  double next_odom = t0;
  const double ping_period = 1.0 / c.sonar.rate;
  double next_ping = sonar_on ? t0 : std::numeric_limits<double>::infinity();
  const double image_period = camera ? 1.0 / camera_rate : 0.0;
  double next_image = camera ? t0 : std::numeric_limits<double>::infinity();
  uint32_t sweep_index = 0, ping_index = 0, image_index = 0;
  const double eps = 1e-9;
  while (true) {
    const double t = std::min({next_sweep, next_odom, next_ping, next_image});
    if (t > end_ + eps) break;
    if (next_image <= std::min({next_odom, next_sweep, next_ping})) {
      caster.setState(earthTHull(world_, c.motion, t), waterLevel(world_, c.motion, t));
      sink.cameraImage(robot.name, t,
                       camera->render(cameraPose(t), c.seed * 3000017u + image_index));
      ++image_index;
      next_image = t0 + image_index * image_period;
    } else if (next_ping <= next_odom && next_ping <= next_sweep) {
      caster.setState(earthTHull(world_, c.motion, t), waterLevel(world_, c.motion, t));
      const SonarPing ping = sonar->ping(sonarPose(t), c.seed * 2000003u + ping_index);
      sink.sonarPing(robot.name, t, ping);
      ++ping_index;
      next_ping = t0 + ping_index * ping_period;
    } else if (next_odom <= next_sweep) {
      const BodyState body = trajectory_.state(t);
      const Eigen::Isometry3d& earth_T_base = body.pose;
      const Eigen::Isometry3d hull_T_base =
          earthTHull(world_, c.motion, t).inverse() * earth_T_base;
      sink.groundTruth(robot.name, t, hull_T_base);
      sink.odometry(robot.name, t, drift.at(t) * earth_T_odom_.inverse() * earth_T_base);
      if (!mav) sink.tiltUnit(robot.name, t, c.auvTTilt(body.tilt));
      next_odom = t0 + std::round((t - t0) / odom_period + 1.0) * odom_period;
    } else {
      // The whole sweep must lie within the survey.
      if (t + sweep_period <= end_ + eps) {
        const double mid = t + 0.5 * sweep_period;
        caster.setState(earthTHull(world_, c.motion, mid), waterLevel(world_, c.motion, mid));
        common::PointCloud sweep = lidar.sweep(
            t, [&](double s) { return bodyPose(s) * c.mav_T_lidar; },
            c.seed * 1000003u + sweep_index);
        sweep.frame_id = robot.name + "/os_sensor";
        sink.lidarSweep(robot.name, sweep);
      }
      ++sweep_index;
      next_sweep = t0 + sweep_index * sweep_period;
    }
    if (progress) progress(t - t0, end_ - t0);
  }
}

}  // namespace sim
}  // namespace hull_modelling
