#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/sim/motion.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/survey.h"

using namespace hull_modelling::sim;
namespace mesh = hull_modelling::mesh;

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

// Below the water the section curves in towards the keel, so the shell leans
// out over the AUV (up to 17 degrees from the vertical where the first pass, 1.5
// m deep, sees it; 47 at the second, 3 m deep). The AUV keeps its standoff from
// the shell along the normal, and its tilt unit pitches the sonar up to meet the
// shell square; asked to stay level, it keeps the standoff all the same.
TEST(Missions, AuvFollowsTheSubmergedShellAtItsStandoff) {
  HullWorldConfig hull;
  const World world = makeHullWorld(hull);
  const mesh::ClosestPointQuery shell(world.structure.mesh);  // in hull
  const Eigen::Isometry3d& earth_T_hull = world.earth_T_hull;
  const Eigen::Isometry3d hull_T_earth = earth_T_hull.inverse();
  RayCaster caster(world);
  caster.setState(earth_T_hull, world.water_level);
  const SurveyConfig survey;
  MissionConfig mission;
  const TankWorldConfig tank;
  for (const bool tilt : {true, false}) {
    mission.auv_tilt_to_shell = tilt;
    const WaypointTrajectory t =
        auvMission(world, hull, tank, mission, 0.0, survey.auv_T_sonar.translation().x());
    double steepest = 0.0;
    for (double s = 0; s < t.endTime(); s += 1.0) {
      const BodyState b = t.state(s);
      const Eigen::Vector3d p = b.pose.translation();
      EXPECT_LT(p.z(), -1.0);
      const mesh::ClosestPoint c = shell.closest(hull_T_earth * p, 3.0);
      ASSERT_TRUE(c.found()) << s;
      EXPECT_NEAR(c.distance, mission.auv_standoff, 0.1) << s;
      const Eigen::Isometry3d sonar = hull_T_earth * b.pose * survey.auvTSonar(b.tilt);
      // The sonar's axis meets the shell square in the ship's cross-section (the
      // shell's facets are 0.225 m high: their slopes step by up to 8 degrees).
      const Eigen::Vector3d axis = sonar.linear().col(2);  // the sonar looks along its z
      EXPECT_NEAR(axis.x(), 0.0, 1e-9) << s;
      // (1 cm off the stations, where a ray along a facet edge may slip through.)
      const RayHit hit =
          caster.cast(earth_T_hull * (sonar.translation() + Eigen::Vector3d(0.01, 0, 0)),
                      earth_T_hull.linear() * axis, 0.0, 3.0);
      ASSERT_TRUE(hit.hit && hit.on_structure) << s;
      const Eigen::Vector3d in = -(hull_T_earth.linear() * hit.normal);  // into the shell
      const double pitch = std::atan2(-axis.z(), std::abs(axis.y()));
      if (tilt) {
        EXPECT_NEAR(pitch, std::atan2(-in.z(), std::abs(in.y())), 5.0 * M_PI / 180.0) << s;
      } else {
        EXPECT_NEAR(pitch, 0.0, 1e-9) << s;
      }
      steepest = std::min(steepest, b.tilt);
    }
    if (tilt) {
      EXPECT_LT(steepest, -40.0 * M_PI / 180.0);  // up
    } else {
      EXPECT_EQ(steepest, 0.0);
    }
  }
  // A dry tank has no water for it.
  EXPECT_THROW(auvMission(makeTankWorld(tank), hull, tank, mission, 0.0), std::invalid_argument);
}

// In the flooded tank the AUV circles once round at each depth, 1 m inside the
// wall's flats (15 cos(1 deg) = 14.998 m from the axis), facing the wall, and
// changes depth straight down it.
TEST(Missions, AuvCirclesInsideTheFloodedTankAtItsStandoff) {
  TankWorldConfig tank;
  tank.fill_level = 16.0;
  const World world = makeTankWorld(tank);
  const MissionConfig mission;
  const WaypointTrajectory t = auvMission(world, HullWorldConfig(), tank, mission, 0.0);
  const double flats = 15.0 * std::cos(M_PI / 180.0);
  double turned = 0.0, last_azimuth = 0.0;
  size_t shallow = 0, deep = 0;
  for (double s = 0; s <= t.endTime(); s += 0.5) {
    const BodyState b = t.state(s);
    const Eigen::Vector3d p = b.pose.translation();
    const double radius = p.head<2>().norm(), azimuth = std::atan2(p.y(), p.x());
    // 2 m chords cut at most r (1 - cos(pi / 44)) = 3.6 cm into the standoff.
    EXPECT_LE(flats - radius, mission.auv_standoff + 0.04) << s;
    EXPECT_GE(flats - radius, mission.auv_standoff - 1e-9) << s;
    // Facing out along the radius, towards the wall.
    const Eigen::Vector3d forward = b.pose.linear().col(0);
    EXPECT_GT(forward.head<2>().dot(p.head<2>() / radius), std::cos(0.08)) << s;
    EXPECT_NEAR(forward.z(), 0.0, 1e-12);
    // Between the depths, 1.5 and 3 m below the water at 16 m.
    EXPECT_GE(p.z(), 16.0 - 3.0 - 1e-9);
    EXPECT_LE(p.z(), 16.0 - 1.5 + 1e-9);
    shallow += std::abs(p.z() - 14.5) < 1e-9;
    deep += std::abs(p.z() - 13.0) < 1e-9;
    if (s > 0) turned += std::abs(std::remainder(azimuth - last_azimuth, 2.0 * M_PI));
    last_azimuth = azimuth;
  }
  // Once round at each depth, at a walking pace.
  EXPECT_NEAR(turned, 4.0 * M_PI, 0.05);
  EXPECT_GT(shallow, 400u);
  EXPECT_GT(deep, 400u);
  EXPECT_LT(t.endTime(), 900.0);
  // Depths that leave the water or reach the floor are refused.
  MissionConfig bad = mission;
  bad.depths = {1.5, 15.8};
  EXPECT_THROW(auvMission(world, HullWorldConfig(), tank, bad, 0.0), std::invalid_argument);
  bad.depths = {-1.0};
  EXPECT_THROW(auvMission(world, HullWorldConfig(), tank, bad, 0.0), std::invalid_argument);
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

// The look at the marker, by hand: 5 m from its centre horizontally, 0.7 rad
// round from its outward normal towards the side the MAV comes from, 1.5 m above
// it, facing it, held 3 s.
TEST(Missions, MarkerLookGeometry) {
  const World world = makeHullWorld();
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  const Eigen::Vector3d c = earth_T_tag.translation();
  MissionConfig m;
  for (const double side : {1.0, -1.0}) {  // from the bow, from the stern
    const Waypoint look = markerLook(world, m, c + Eigen::Vector3d(side * 20.0, -10.0, 0.0));
    const Eigen::Vector3d d = look.position - c;
    EXPECT_NEAR(d.z(), 1.5, 1e-9);
    EXPECT_NEAR(std::hypot(d.x(), d.y()), 5.0, 1e-9);
    // The outward normal of the ship's starboard marker is -y.
    EXPECT_NEAR(d.y(), -5.0 * std::cos(0.7), 1e-9);
    EXPECT_NEAR(d.x(), side * 5.0 * std::sin(0.7), 1e-9);
    EXPECT_NEAR(std::cos(look.yaw), -d.x() / 5.0, 1e-9);
    EXPECT_NEAR(std::sin(look.yaw), -d.y() / 5.0, 1e-9);
    EXPECT_EQ(look.hold, 3.0);
  }
}

namespace {

// The horizontal distance from p to the ship's shell at p's height.
double shellClearance(const HullWorldConfig& hull, const Eigen::Vector3d& p) {
  double d = std::numeric_limits<double>::infinity();
  for (double x = -0.5 * hull.length; x <= 0.5 * hull.length; x += 0.1) {
    const double y = hullHalfBreadth(hull, x, std::min(p.z(), hull.freeboard));
    d = std::min(d, std::hypot(p.x() - x, std::abs(p.y()) - y));
  }
  return d;
}

}  // namespace

// The MAV flies to the marker before its passes, holds still there facing it,
// and stays clear of the shell on the way, wherever the marker is along the ship.
TEST(Missions, MavLooksAtTheMarkerBeforeItsPasses) {
  for (const double marker_x : {28.0, 0.0, -30.0}) {
    HullWorldConfig hull;
    hull.marker_x = marker_x;
    const World world = makeHullWorld(hull);
    MissionConfig mission;
    const WaypointTrajectory t = mavMission(world, hull, TankWorldConfig(), mission, 0.0);
    const Eigen::Vector3d c = (world.earth_T_hull * world.marker.hull_T_tag).translation();
    double at_look = -1.0, on_pass = -1.0, clearance = 1e9;
    for (double s = 0; s < t.endTime(); s += 0.1) {
      const BodyState b = t.state(s);
      const Eigen::Vector3d p = b.pose.translation();
      const Eigen::Vector3d d = p - c;
      if (at_look < 0 && std::abs(std::hypot(d.x(), d.y()) - 5.0) < 0.01 &&
          std::abs(d.z() - 1.5) < 0.01 && b.velocity.norm() < 1e-6) {
        at_look = s;
        // Facing the marker.
        const Eigen::Vector3d forward = b.pose.linear().col(0);
        EXPECT_GT(forward.dot(-Eigen::Vector3d(d.x(), d.y(), 0).normalized()), 0.999);
      }
      // The end of the first pass, past the stern.
      if (on_pass < 0 && p.x() < -0.5 * hull.length) on_pass = s;
      if (at_look < 0) clearance = std::min(clearance, shellClearance(hull, p));
    }
    ASSERT_GE(at_look, 0.0) << "marker at x = " << marker_x << ": never at the look point";
    EXPECT_LT(at_look, on_pass) << "marker at x = " << marker_x;
    EXPECT_GE(clearance, 2.5) << "marker at x = " << marker_x;
  }
}

// A bag that starts `skip` seconds into the mission: the first message is stamped
// at start_time with the robot where the whole mission has it `skip` seconds in,
// and the odometry frame starts there.
TEST(Survey, SkipStartsTheBagLaterInTheMission) {
  class Poses : public SurveySink {
   public:
    void lidarSweep(const std::string&, const hull_modelling::common::PointCloud&) override {}
    void odometry(const std::string&, double stamp, const Eigen::Isometry3d& odom_T_base) override {
      if (odom.empty()) first_odom = stamp;
      odom.push_back(odom_T_base);
    }
    void groundTruth(const std::string&, double stamp, const Eigen::Isometry3d& p) override {
      if (truth.empty()) first_truth = stamp;
      truth.push_back(p);
    }
    std::vector<Eigen::Isometry3d> odom, truth;
    double first_odom = -1, first_truth = -1;
  };
  SurveyConfig whole;
  whole.motion.stopWaves();
  const SurveySimulator reference(whole);
  SurveyConfig c = whole;
  c.skip = 30.0;
  c.duration = 0.5;
  c.lidar.rows = 4;
  c.lidar.columns = 512;
  c.mav_camera_rate = 0.0;
  SurveySimulator simulator(c);
  Poses sink;
  simulator.run(sink);
  ASSERT_FALSE(sink.truth.empty());
  EXPECT_DOUBLE_EQ(sink.first_truth, c.start_time);
  EXPECT_DOUBLE_EQ(sink.first_odom, c.start_time);
  const Eigen::Isometry3d expected =
      earthTHull(simulator.world(), c.motion, c.start_time).inverse() *
      reference.trajectory().state(whole.start_time + 30.0).pose;
  EXPECT_TRUE(sink.truth.front().isApprox(expected, 1e-9));
  // The odometry frame: the first pose, levelled (the body tilts as it flies).
  const Eigen::Matrix3d r = sink.odom.front().linear();
  EXPECT_TRUE(sink.odom.front().translation().isZero(1e-9));
  EXPECT_NEAR(std::atan2(r(1, 0), r(0, 0)), 0.0, 1e-9);
  EXPECT_NEAR(simulator.endTime(), c.start_time + 0.5, 1e-9);

  c.skip = -1.0;
  EXPECT_THROW(SurveySimulator{c}, std::invalid_argument);
  c.skip = reference.trajectory().endTime() - whole.start_time + 1.0;
  EXPECT_THROW(SurveySimulator{c}, std::invalid_argument);
}
