#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "test_support.h"

using namespace hull_modelling;

namespace {

// Lines with at least 100 usable returns, and how many of them have edges.
std::pair<size_t, size_t> linesWithEdges(const odometry::FeatureSet& set) {
  std::vector<bool> has(set.line_points.size(), false);
  for (uint16_t l : set.edge_lines) has[l] = true;
  size_t dense = 0, with_edges = 0;
  for (size_t l = 0; l < set.line_points.size(); ++l) {
    if (set.line_points[l] < 100) continue;
    ++dense;
    with_edges += has[l];
  }
  return {dense, with_edges};
}

std::vector<common::PointCloud> readSweeps(const std::string& path) {
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  std::vector<common::PointCloud> sweeps;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/ouster/points"))) {
    if (const auto msg = m.instantiate<sensor_msgs::PointCloud2>()) {
      sweeps.push_back(conversions::fromMsg(*msg));
    }
  }
  return sweeps;
}

}  // namespace

TEST(OdometryRealData, Os1_64SweepHasEdgesOnEveryLine) {
  const std::string path = test::dataPath("ouster/os1_64_single.bag");
  HULL_REQUIRE_DATA(path);
  const auto sweeps = readSweeps(path);
  ASSERT_EQ(sweeps.size(), 1u);
  odometry::FeatureConfig f;
  f.r_min = 0.3;
  const odometry::FeatureSet set = odometry::extractFeatures(sweeps[0], f);
  EXPECT_EQ(set.lines, 64u);
  EXPECT_GT(set.edges.size(), 64u * 3);
  // The bottom rows of this indoor frame hold only a handful of returns; every
  // line with at least 100 has edges.
  const auto [dense, with_edges] = linesWithEdges(set);
  EXPECT_GE(dense, 50u);
  EXPECT_EQ(with_edges, dense);
}

TEST(OdometryRealData, Os1_128MotionsMatchTheReferencePoses) {
  const std::string path = test::dataPath("ouster/os1_128_three.bag");
  const std::string poses = test::dataPath("ouster/os1_128_three_poses_tum.txt");
  HULL_REQUIRE_DATA(path);
  HULL_REQUIRE_DATA(poses);
  const auto sweeps = readSweeps(path);
  ASSERT_EQ(sweeps.size(), 3u);
  const common::Trajectory reference = common::readTum(poses);
  ASSERT_EQ(reference.size(), 3u);
  odometry::OdometryConfig c;
  c.asynchronous_mapping = false;
  c.features.scan_lines = 128;
  odometry::LidarOdometry odom(c);
  for (const auto& s : sweeps) {
    const odometry::FeatureSet set = odometry::extractFeatures(s, c.features);
    EXPECT_EQ(set.lines, 128u);
    const auto [dense, with_edges] = linesWithEdges(set);
    EXPECT_GE(dense, 120u);
    EXPECT_EQ(with_edges, dense);
    const auto r = odom.process(s);
    EXPECT_NE(r.status, odometry::OdometryResult::Status::kSkipped) << r.message;
    EXPECT_NE(r.status, odometry::OdometryResult::Status::kFeatureless) << r.message;
  }
  const auto& est = odom.trajectory().poses();
  ASSERT_EQ(est.size(), 3u);
  for (size_t i = 1; i < 3; ++i) {
    EXPECT_NEAR(est[i].stamp, reference.poses()[i].stamp, 1e-6);
    const Eigen::Vector3d d = est[i].translation - reference.poses()[i].translation;
    EXPECT_LT(d.norm(), 0.05) << "frame " << i << ": " << est[i].translation.transpose() << " vs "
                              << reference.poses()[i].translation.transpose();
  }
}
