#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/odometry/edge_map.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/sim/survey.h"
#include "odometry_flight.h"

using namespace hull_modelling;

TEST(EdgeMap, ScoresStartAtZeroAndMoveTowardsTheResiduals) {
  odometry::EdgeMap map(10.0, 0.2);
  const Eigen::Vector3f a(1.05f, 2.05f, 0.05f), b(-3.05f, 0.15f, 4.05f);
  map.insert({a, b});
  std::vector<float> scores;
  std::vector<Eigen::Vector3f> points = map.extract(Eigen::Vector3f::Zero(), 20.0, &scores);
  ASSERT_EQ(points.size(), 2u);
  ASSERT_EQ(scores.size(), 2u);
  EXPECT_EQ(scores[0], 0.f);
  EXPECT_EQ(scores[1], 0.f);

  // s += rate * (r2 - s): 0 -> 0.025 -> 0.04375 with r2 = 0.1 and rate 0.25.
  map.updateScores({a}, {0.1f}, 0.25f);
  map.updateScores({a}, {0.1f}, 0.25f);
  // A point of b's voxel that is not the stored point, and a point outside the
  // map, change nothing.
  map.updateScores({b + Eigen::Vector3f(0.01f, 0.f, 0.f), Eigen::Vector3f(50.f, 0.f, 0.f)},
                   {1.f, 1.f}, 0.5f);
  // A point inserted into an occupied voxel keeps the stored point and its score.
  map.insert({a + Eigen::Vector3f(0.02f, 0.f, 0.f)});
  EXPECT_EQ(map.size(), 2u);
  points = map.extract(Eigen::Vector3f::Zero(), 20.0, &scores);
  ASSERT_EQ(points.size(), 2u);
  for (size_t i = 0; i < points.size(); ++i) {
    if (points[i] == a) {
      EXPECT_NEAR(scores[i], 0.04375f, 1e-6f);
    } else {
      EXPECT_EQ(points[i], b);
      EXPECT_EQ(scores[i], 0.f);
    }
  }
  // Without the scores argument only the points come back; all() too.
  EXPECT_EQ(map.extract(Eigen::Vector3f::Zero(), 20.0).size(), 2u);
  EXPECT_EQ(map.all().size(), 2u);
  // NaN points and mismatched lengths are ignored.
  map.updateScores({Eigen::Vector3f::Constant(NAN), a}, {1.f}, 1.f);
  map.extract(Eigen::Vector3f::Zero(), 20.0, &scores);
  EXPECT_NEAR(scores[points[0] == a ? 0 : 1], 0.04375f, 1e-6f);
}

TEST(EdgeMap, LocalMapScoresDefaultToZero) {
  const odometry::LocalMap none({Eigen::Vector3f(1, 2, 3), Eigen::Vector3f(4, 5, 6)});
  ASSERT_EQ(none.scores().size(), 2u);
  EXPECT_EQ(none.scores()[0], 0.f);
  EXPECT_EQ(none.scores()[1], 0.f);
  const odometry::LocalMap given({Eigen::Vector3f(1, 2, 3)}, {0.5f});
  EXPECT_EQ(given.scores()[0], 0.5f);
}

TEST(LidarOdometry, ShortFlightInWavesIsNoWorseInTheHullFrameThanARigidEarthTrack) {
  // 20 s of the MAV's hull survey with the simulator's default waves: take-off
  // from the quay, climb and the approach to the bow. Near the quay the static
  // ground and sheds dominate the scene, so the odometry follows `earth`; in
  // `hull` it can then be no better than the true earth-fixed trajectory, whose
  // error there is the ship's own motion at the robot (about 0.15 m). Mixing the
  // two bodies would add to it. With the default configuration.
  sim::SurveyConfig config;
  config.world = "hull";
  config.scenario = "mav";
  config.duration = 20.0;
  config.mav_camera_rate = 0.0;
  ASSERT_GT(config.motion.heave_amplitude, 0.0);
  ASSERT_GT(config.motion.roll_amplitude, 0.0);
  odometry::OdometryConfig oc;
  oc.asynchronous_mapping = false;  // deterministic for tests
  oc.base_T_sensor = config.mav_T_lidar;
  odometry::LidarOdometry odom(oc);
  sim::SurveySimulator simulator(config);
  test::OdometryFlight sink(&odom, simulator, config.motion);
  simulator.run(sink);
  EXPECT_GE(sink.tracked, 195u);
  const common::TrajectoryError in_earth =
      common::absoluteTrajectoryError(odom.trajectory(), sink.earth);
  const common::TrajectoryError in_hull =
      common::absoluteTrajectoryError(odom.trajectory(), sink.hull);
  // The earth-fixed trajectory, seen from the moving ship.
  const common::TrajectoryError rigid = common::absoluteTrajectoryError(sink.earth, sink.hull);
  EXPECT_EQ(in_hull.matched, odom.trajectory().size());
  EXPECT_GT(in_hull.path_length, 15.0);
  EXPECT_GT(rigid.rmse, 0.10);  // the waves move the ship against the quay
  EXPECT_LT(in_earth.rmse, 0.05);
  EXPECT_LT(in_earth.rmse, 0.003 * in_earth.path_length);
  EXPECT_LT(in_hull.rmse, rigid.rmse + 0.02);
}
