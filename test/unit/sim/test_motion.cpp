#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/sim/motion.h"

using namespace hull_modelling::sim;

TEST(WaypointTrajectory, MinimumJerkSegmentsRespectTheLimits) {
  WaypointTrajectory::Limits limits;
  limits.max_speed = 2.0;
  limits.max_yaw_rate = 0.5;
  const WaypointTrajectory t(
      {{{0, 0, 0}, 0.0, 1.0}, {{30, 0, 0}, 0.0, 2.0}, {{30, 0, 0}, M_PI, 0.0}}, limits, 100.0);
  // 1 s hold, 30 m at a peak of 2 m/s (1.875 * 30 / 2 = 28.125 s), 2 s hold,
  // then half a turn at 0.5 rad/s peak (1.875 * pi / 0.5 s).
  EXPECT_NEAR(t.endTime(), 100.0 + 1.0 + 28.125 + 2.0 + 1.875 * M_PI / 0.5, 1e-9);
  EXPECT_TRUE(t.state(100.5).pose.translation().isZero());
  const BodyState mid = t.state(101.0 + 28.125 / 2);
  EXPECT_NEAR(mid.pose.translation().x(), 15.0, 1e-9);
  EXPECT_NEAR(mid.velocity.x(), 2.0, 1e-9);  // the peak is in the middle
  EXPECT_NEAR(mid.acceleration.norm(), 0.0, 1e-9);
  double max_speed = 0;
  for (double s = 100; s < t.endTime(); s += 0.05) {
    max_speed = std::max(max_speed, t.state(s).velocity.norm());
    EXPECT_LE(std::abs(t.state(s).yaw_rate), 0.5 + 1e-9);
  }
  EXPECT_NEAR(max_speed, 2.0, 1e-3);
  EXPECT_NEAR(t.state(101.0 + 28.125).velocity.norm(), 0.0, 1e-12);
  // Yaw turns the short way round and ends at pi.
  const Eigen::Matrix3d r = t.state(t.endTime()).pose.linear();
  EXPECT_NEAR(std::atan2(r(1, 0), r(0, 0)), M_PI, 1e-9);
  EXPECT_THROW(WaypointTrajectory({}, limits, 0.0), std::invalid_argument);
}

TEST(Missions, MavTakesOffRastersTheStarboardSideAndLands) {
  HullWorldConfig hull;
  const World world = makeHullWorld(hull);
  MissionConfig mission;
  const WaypointTrajectory t = mavMission(world, hull, TankWorldConfig(), mission, 0.0);
  const Eigen::Vector3d start = t.state(0).pose.translation();
  const Eigen::Vector3d end = t.state(t.endTime()).pose.translation();
  EXPECT_NEAR(start.z(), hull.quay_height + 0.15, 1e-9);  // on the quay
  EXPECT_TRUE(start.isApprox(end));
  double min_x = 1e9, max_x = -1e9, max_speed = 0, max_tilt = 0;
  for (double s = 0; s < t.endTime(); s += 0.1) {
    const BodyState b = t.state(s);
    const Eigen::Vector3d p = b.pose.translation();
    max_speed = std::max(max_speed, b.velocity.norm());
    max_tilt = std::max(max_tilt, std::acos(std::min(1.0, b.pose.linear()(2, 2))));
    if (p.y() < -0.5 * hull.beam - 5.0) {  // on a starboard pass
      min_x = std::min(min_x, p.x());
      max_x = std::max(max_x, p.x());
      // Never closer than 5 m or farther than 15 m from the shell at its height.
      const double side = -hullHalfBreadth(hull, p.x(), std::min(p.z(), hull.freeboard));
      if (std::abs(p.x()) < 0.4 * hull.length) {
        EXPECT_GE(side - p.y(), 5.0);
        EXPECT_LE(side - p.y(), 15.0);
      }
    }
  }
  EXPECT_LT(min_x, -0.5 * hull.length);  // the whole length
  EXPECT_GT(max_x, 0.5 * hull.length);
  EXPECT_LE(max_speed, 2.0 + 1e-6);
  EXPECT_GT(max_speed, 1.5);
  EXPECT_LT(max_tilt, 0.2);
}

TEST(Missions, AuvFollowsTheSubmergedShellAtItsStandoff) {
  HullWorldConfig hull;
  const World world = makeHullWorld(hull);
  MissionConfig mission;
  const WaypointTrajectory t = auvMission(world, hull, mission, 0.0);
  for (double s = 0; s < t.endTime(); s += 1.0) {
    const Eigen::Vector3d p = t.state(s).pose.translation();
    EXPECT_LT(p.z(), -1.0);
    const double gap = -hullHalfBreadth(hull, p.x(), p.z()) - p.y();
    EXPECT_NEAR(gap, mission.auv_standoff, 0.1);
  }
  EXPECT_THROW(auvMission(makeTankWorld(), hull, mission, 0.0), std::invalid_argument);
}

TEST(Drift, StartsAtIdentityGrowsAndRepeatsForASeed) {
  DriftConfig config;
  const DriftModel a(config, 10.0, 310.0, 5), b(config, 10.0, 310.0, 5), c(config, 10.0, 310.0, 6);
  EXPECT_TRUE(a.at(10.0).isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(a.at(200.0).isApprox(b.at(200.0)));
  EXPECT_FALSE(a.at(200.0).isApprox(c.at(200.0)));
  // After 300 s: bias 0.6 m along x plus a walk of 0.01 * sqrt(300) = 0.17 m.
  const Eigen::Vector3d end = a.at(310.0).translation();
  EXPECT_NEAR(end.x(), 0.6, 0.7);
  EXPECT_GT(end.norm(), 0.05);
  EXPECT_LT(end.norm(), 2.0);
}
