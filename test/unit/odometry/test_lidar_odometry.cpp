#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/sim/lidar.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/survey.h"
#include "odometry_flight.h"

using namespace hull_modelling;

namespace {

odometry::OdometryConfig syncConfig() {
  odometry::OdometryConfig c;
  c.asynchronous_mapping = false;  // deterministic for tests
  return c;
}

Eigen::Isometry3d pose(double x, double y, double z, double yaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(x, y, z);
  t.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return t;
}

double angleOf(const Eigen::Isometry3d& t) { return Eigen::AngleAxisd(t.rotation()).angle(); }

void addBox(sim::WorldPart* part, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const int base = static_cast<int>(part->mesh.vertices.size());
  for (int i = 0; i < 8; ++i) {
    part->mesh.vertices.push_back(Eigen::Vector3f(
        (i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z()));
  }
  const int faces[12][3] = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                            {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  for (const auto& f : faces) {
    part->mesh.triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
    part->materials.push_back(sim::Material::kHull);
  }
}

// A 20 x 16 x 6 m hall with four pillars: every degree of freedom is observable.
sim::World hallWorld() {
  sim::World w;
  w.name = "hall";
  addBox(&w.structure, {-10, -8, -0.01}, {10, 8, 0});
  addBox(&w.structure, {-10, -8, 0}, {-9.8, 8, 6});
  addBox(&w.structure, {9.8, -8, 0}, {10, 8, 6});
  addBox(&w.structure, {-10, -8, 0}, {10, -7.8, 6});
  addBox(&w.structure, {-10, 7.8, 0}, {10, 8, 6});
  for (int i = 0; i < 4; ++i) addBox(&w.structure, {-6.0 + 4 * i, -3, 0}, {-5.6 + 4 * i, -2.6, 6});
  return w;
}

// Information of point-to-plane terms for a pose perturbation [rotation about
// the sensor, translation], as the odometry builds it (residuals in units of a
// 5 cm correspondence sigma).
Eigen::Matrix<double, 6, 6> planeInformation(const std::vector<Eigen::Vector3d>& points,
                                             const Eigen::Vector3d& normal) {
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
  for (const Eigen::Vector3d& x : points) {
    Eigen::Matrix<double, 1, 6> j;
    j << x.cross(normal).transpose(), normal.transpose();
    j /= 0.05;
    h += j.transpose() * j;
  }
  return h;
}

}  // namespace

TEST(WeakDirections, AreTheEigenDirectionsBelowThePriorsInformation) {
  // 10 and 1000 times the prior's information on the axes, 0.5 times on one.
  const double sr = 0.01, st = 0.03;
  Eigen::Matrix<double, 6, 1> d;
  d << 10 / (sr * sr), 1000 / (sr * sr), 10 / (sr * sr), 1000 / (st * st), 0.5 / (st * st),
      1000 / (st * st);
  odometry::WeakDirections w = odometry::weakDirections(d.asDiagonal(), sr, st, 1.0);
  EXPECT_EQ(w.count, 1);
  EXPECT_FALSE(w.rotation);
  EXPECT_NEAR(w.ratio, 0.5, 1e-9);
  EXPECT_NEAR(w.axis.y(), 1.0, 1e-9);
  // The threshold counts every direction below it; the weakest is still the position.
  w = odometry::weakDirections(d.asDiagonal(), sr, st, 20.0);
  EXPECT_EQ(w.count, 3);
  EXPECT_FALSE(w.rotation);
  // Told in a frame turned -90 degrees about z: odom's y is that frame's x.
  const Eigen::Matrix3d to_frame =
      Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  w = odometry::weakDirections(d.asDiagonal(), sr, st, 1.0, to_frame);
  EXPECT_NEAR(w.axis.x(), 1.0, 1e-9);
  // A rotation weaker than every position.
  d[2] = 0.1 / (sr * sr);
  w = odometry::weakDirections(d.asDiagonal(), sr, st, 1.0);
  EXPECT_EQ(w.count, 2);
  EXPECT_TRUE(w.rotation);
  EXPECT_NEAR(w.axis.z(), 1.0, 1e-9);
  EXPECT_NEAR(w.ratio, 0.1, 1e-9);
}

TEST(WeakDirections, ACorridorOfPlanesLeavesThePositionAlongIt) {
  // Walls (normal y) and floor (normal z) sampled over 20 m of a corridor: no
  // term moves with x, and rotations are fixed by the spread of the points.
  std::vector<Eigen::Vector3d> walls, floor;
  for (double x = -10; x <= 10; x += 1.0) {
    for (double z = -1; z <= 2; z += 1.0) {
      walls.emplace_back(x, 3, z);
      walls.emplace_back(x, -3, z);
    }
    for (double y = -2; y <= 2; y += 1.0) floor.emplace_back(x, y, -1.5);
  }
  const Eigen::Matrix<double, 6, 6> h = planeInformation(walls, Eigen::Vector3d::UnitY()) +
                                        planeInformation(floor, Eigen::Vector3d::UnitZ());
  const odometry::WeakDirections w = odometry::weakDirections(h, 0.01, 0.03, 1.0);
  EXPECT_EQ(w.count, 1);
  EXPECT_FALSE(w.rotation);
  EXPECT_NEAR(w.axis.x(), 1.0, 1e-9);
  EXPECT_NEAR(w.ratio, 0.0, 1e-9);
  // A wall across the corridor fixes it.
  std::vector<Eigen::Vector3d> end;
  for (double y = -2; y <= 2; y += 0.5) {
    for (double z = -1; z <= 2; z += 1.0) end.emplace_back(10, y, z);
  }
  EXPECT_EQ(
      odometry::weakDirections(h + planeInformation(end, Eigen::Vector3d::UnitX()), 0.01, 0.03, 1.0)
          .count,
      0);
}

TEST(LidarOdometry, ReportsTheHeightAlongAHullSideAsWeakButNotInAHall) {
  // Flying aft at 1 m/s, 2 m above the water and 8 m off the ship's flat
  // starboard side, facing it: the side, nearly vertical, hardly fixes the
  // position along the ship (nor the height, but for the deck edge's top edges).
  const sim::World ship = sim::makeHullWorld(), hall = hallWorld();
  sim::RayCaster ship_caster(ship), hall_caster(hall);
  ship_caster.setState(ship.earth_T_hull, ship.water_level);
  const sim::LidarSimulator ship_lidar(ship_caster, sim::LidarConfig()),
      hall_lidar(hall_caster, sim::LidarConfig());
  auto fly = [](const sim::LidarSimulator& lidar, const Eigen::Vector3d& start, double yaw) {
    odometry::LidarOdometry odom(syncConfig());
    std::vector<odometry::OdometryResult> results;
    for (int k = 0; k < 8; ++k) {
      results.push_back(odom.process(lidar.sweep(
          1.0 + 0.1 * k,
          [&](double t) { return pose(start.x() - (t - 1.0), start.y(), start.z(), yaw); }, k)));
    }
    return results;
  };
  const double y_side = -(0.5 * 14.0 * 1.05 + 8.0);
  const auto side = fly(ship_lidar, {10.0, y_side, 2.0}, M_PI / 2);
  // From the third sweep on (the velocity known, the prior at its normal weight),
  // the weakest direction lies in the plane of the side, never towards it
  // (base_link x faces the hull).
  for (int k = 2; k < 8; ++k) {
    SCOPED_TRACE(k);
    ASSERT_EQ(side[k].status, odometry::OdometryResult::Status::kTracking) << side[k].message;
    EXPECT_GE(side[k].weak.count, 1);
    EXPECT_FALSE(side[k].weak.rotation);
    EXPECT_LT(side[k].weak.ratio, 0.1);
    EXPECT_LT(std::abs(side[k].weak.axis.x()), 0.3) << side[k].weak.axis.transpose();
    EXPECT_NE(side[k].message.find("position along base_link"), std::string::npos)
        << side[k].message;
  }
  const auto room = fly(hall_lidar, {2.0, 1.0, 1.5}, 0.3);
  for (int k = 1; k < 8; ++k) {
    SCOPED_TRACE(k);
    ASSERT_EQ(room[k].status, odometry::OdometryResult::Status::kTracking) << room[k].message;
    EXPECT_EQ(room[k].weak.count, 0) << room[k].message;
    EXPECT_GT(room[k].weak.ratio, 5.0);
    EXPECT_TRUE(room[k].message.empty()) << room[k].message;
  }
}

TEST(LidarOdometry, TopEdgesHoldTheHeightAlongAHullSide) {
  // 6 s aft at 1 m/s along the flat starboard side, 8 m off, rising and sinking
  // by 0.3 m with a 4 s period; nothing farther than 25 m is used (no quay
  // across the basin). Without top edges the height is left to the motion prior.
  const sim::World ship = sim::makeHullWorld();
  sim::RayCaster caster(ship);
  caster.setState(ship.earth_T_hull, ship.water_level);
  const sim::LidarSimulator lidar(caster, sim::LidarConfig());
  const double y_side = -(0.5 * 14.0 * 1.05 + 8.0);
  auto at = [&](double t) {
    return pose(10.0 - (t - 1.0), y_side, 2.0 + 0.3 * std::sin(2 * M_PI * (t - 1.0) / 4.0),
                M_PI / 2);
  };
  auto heightError = [&](int top_edges) {
    odometry::OdometryConfig c = syncConfig();
    c.features.r_max = 25.0;
    c.features.top_edges_per_sector = top_edges;
    odometry::LidarOdometry odom(c);
    double sum2 = 0.0;
    const int sweeps = 60;
    for (int k = 0; k < sweeps; ++k) {
      const double t = 1.0 + 0.1 * k;
      const auto r = odom.process(lidar.sweep(t, at, k));
      EXPECT_NE(r.status, odometry::OdometryResult::Status::kSkipped);
      const double truth = (at(1.0).inverse() * at(t)).translation().z();
      sum2 += std::pow(r.odom_T_base.translation().z() - truth, 2);
    }
    return std::sqrt(sum2 / sweeps);
  };
  // RMS height error, m: 0.03 with top edges, 0.35 without.
  EXPECT_LT(heightError(30), 0.05);
  EXPECT_GT(heightError(0), 0.15);
}

TEST(LidarOdometry, RecoversAKnownMotionBetweenTwoSimulatedSweeps) {
  const sim::World world = hallWorld();
  sim::RayCaster caster(world);
  sim::LidarSimulator lidar(caster, sim::LidarConfig());
  // Each sweep taken from one pose: the solver alone, without deskewing (which
  // would assume the robot moved during the sweeps).
  const Eigen::Isometry3d a = pose(1.0, 1.0, 1.5, 0.3);
  const Eigen::Isometry3d b = a * pose(0.30, -0.20, 0.05, 2.0 * M_PI / 180);
  odometry::OdometryConfig config = syncConfig();
  config.deskew = false;
  odometry::LidarOdometry odom(config);
  const auto ra = odom.process(lidar.sweep(
      10.0, [&](double) { return a; }, 1));
  EXPECT_EQ(ra.status, odometry::OdometryResult::Status::kFirst);
  EXPECT_TRUE(ra.odom_T_base.isApprox(Eigen::Isometry3d::Identity()));
  const auto rb = odom.process(lidar.sweep(
      10.1, [&](double) { return b; }, 2));
  ASSERT_EQ(rb.status, odometry::OdometryResult::Status::kTracking) << rb.message;
  EXPECT_GT(rb.correspondences, 100u);
  const Eigen::Isometry3d truth = a.inverse() * b;
  const Eigen::Isometry3d error = truth.inverse() * rb.odom_T_base;
  EXPECT_LT(error.translation().norm(), 0.01) << rb.odom_T_base.translation().transpose();
  EXPECT_LT(angleOf(error), 0.1 * M_PI / 180);
}

TEST(LidarOdometry, ShortSimulatedFlightStaysWithinTheErrorBounds) {
  // 20 s of the MAV's hull survey in calm water: take-off, climb and the turn
  // round the bow. Error against the trajectory in `earth` (quays, ground).
  sim::SurveyConfig config;
  config.world = "hull";
  config.scenario = "mav";
  config.duration = 20.0;
  config.mav_camera_rate = 0.0;
  config.motion.stopWaves();
  odometry::OdometryConfig oc = syncConfig();
  oc.base_T_sensor = config.mav_T_lidar;
  odometry::LidarOdometry odom(oc);
  sim::SurveySimulator simulator(config);
  test::OdometryFlight sink(&odom, simulator, config.motion);
  simulator.run(sink);
  EXPECT_GE(sink.tracked, 195u);
  const common::TrajectoryError e = common::absoluteTrajectoryError(odom.trajectory(), sink.earth);
  EXPECT_EQ(e.matched, odom.trajectory().size());
  EXPECT_GT(e.path_length, 15.0);
  EXPECT_LT(e.rmse, 0.10);
  EXPECT_LT(e.rmse, 0.003 * e.path_length);
}

TEST(LidarOdometry, EmptyNanAndFeaturelessSweepsAndTimeJumps) {
  const sim::World world = sim::makeTankWorld();
  sim::RayCaster caster(world);
  sim::LidarSimulator lidar(caster, sim::LidarConfig());
  odometry::LidarOdometry odom(syncConfig());
  common::PointCloud empty;
  empty.stamp = 1.0;
  EXPECT_EQ(odom.process(empty).status, odometry::OdometryResult::Status::kSkipped);
  common::PointCloud nans = lidar.sweep(
      1.0, [](double) { return pose(24, 6, 3, 2.8); }, 1);
  for (auto& p : nans.points) p.setConstant(NAN);
  const auto rn = odom.process(nans);
  EXPECT_EQ(rn.status, odometry::OdometryResult::Status::kSkipped);
  EXPECT_FALSE(rn.message.empty());
  EXPECT_TRUE(odom.trajectory().empty());

  // Three sweeps moving at 1 m/s along x, then one with almost no edges.
  for (int k = 0; k < 3; ++k) {
    const auto r = odom.process(lidar.sweep(
        2.0 + 0.1 * k, [&](double) { return pose(24.0 + 0.1 * k, 6, 3, 2.8); }, 10 + k));
    EXPECT_NE(r.status, odometry::OdometryResult::Status::kSkipped);
  }
  common::PointCloud sparse = lidar.sweep(
      2.3, [](double) { return pose(24.3, 6, 3, 2.8); }, 20);
  for (size_t i = 0; i < sparse.size(); ++i) {
    if (sparse.ring[i] != 30) sparse.points[i].setConstant(NAN);
  }
  const auto rf = odom.process(sparse);
  EXPECT_EQ(rf.status, odometry::OdometryResult::Status::kFeatureless);
  // It follows the constant-velocity prior: 0.1 m further along the same line.
  const auto& poses = odom.trajectory().poses();
  ASSERT_EQ(poses.size(), 4u);
  EXPECT_NEAR((poses[3].translation - poses[2].translation).norm(),
              (poses[2].translation - poses[1].translation).norm(), 1e-6);

  // A bag that loops: time goes back, the odometry restarts.
  const auto rr = odom.process(lidar.sweep(
      2.0, [](double) { return pose(24, 6, 3, 2.8); }, 30));
  EXPECT_EQ(rr.status, odometry::OdometryResult::Status::kReset);
  EXPECT_EQ(odom.trajectory().size(), 1u);
}

TEST(LidarOdometry, AsynchronousMappingGivesTheSameKindOfResult) {
  const sim::World world = hallWorld();
  sim::RayCaster caster(world);
  sim::LidarSimulator lidar(caster, sim::LidarConfig());
  odometry::OdometryConfig c;
  c.asynchronous_mapping = true;
  odometry::LidarOdometry odom(c);
  // Moving at 0.5 m/s during and between the sweeps.
  for (int k = 0; k < 10; ++k) {
    odom.process(lidar.sweep(
        5.0 + 0.1 * k, [&](double t) { return pose(1.0 + 0.5 * (t - 5.0), 1, 1.5, 0.3); }, k));
  }
  odom.waitForMapping();
  const Eigen::Vector3d moved = odom.trajectory().poses().back().translation;
  const Eigen::Vector3d truth =
      pose(1, 1, 1.5, 0.3).linear().transpose() * Eigen::Vector3d(0.45, 0, 0);
  // The first two sweeps cannot be deskewed (no velocity yet) and are smeared by
  // up to 5 cm; the map they start keeps part of that.
  EXPECT_LT((moved - truth).norm(), 0.05);
  EXPECT_GT(odom.mapPoints().size(), 500u);
  EXPECT_GT(odom.localMapPoints().size(), 500u);
}

TEST(LidarOdometry, MapConsistencyScoresKeepARigidSceneAccurate) {
  // In a rigid scene every map point agrees with the others: scoring them must
  // not bias the registration. 2 s at 0.5 m/s in the hall with the scores on.
  const sim::World world = hallWorld();
  sim::RayCaster caster(world);
  sim::LidarSimulator lidar(caster, sim::LidarConfig());
  odometry::OdometryConfig c = syncConfig();
  c.consistency_sigma = 0.05;
  c.consistency_rate = 0.2;
  odometry::LidarOdometry odom(c);
  for (int k = 0; k < 20; ++k) {
    const auto r = odom.process(lidar.sweep(
        5.0 + 0.1 * k, [&](double t) { return pose(1.0 + 0.5 * (t - 5.0), 1, 1.5, 0.3); }, k));
    if (k > 0) {
      ASSERT_EQ(r.status, odometry::OdometryResult::Status::kTracking) << r.message;
    }
  }
  const Eigen::Vector3d moved = odom.trajectory().poses().back().translation;
  const Eigen::Vector3d truth =
      pose(1, 1, 1.5, 0.3).linear().transpose() * Eigen::Vector3d(0.95, 0, 0);
  EXPECT_LT((moved - truth).norm(), 0.05) << moved.transpose() << " | " << truth.transpose();
}
