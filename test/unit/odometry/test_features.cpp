#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/odometry/features.h"

using namespace hull_modelling;
using odometry::extractFeatures;
using odometry::FeatureConfig;

namespace {

// An organized sweep from the centre of a square room with walls at +/-5 m:
// each row is one scan line at a small elevation, columns go round as in
// ouster-ros (azimuth pi - 2 pi col / width).
common::PointCloud squareRoom(int rows, int cols) {
  common::PointCloud c;
  c.width = cols;
  c.height = rows;
  for (int r = 0; r < rows; ++r) {
    const double el = 0.1 - 0.2 * r / std::max(1, rows - 1);
    for (int col = 0; col < cols; ++col) {
      const double az = M_PI - 2 * M_PI * col / cols;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
      const double t = 5.0 / std::max(std::abs(d.x()), std::abs(d.y()));
      c.points.push_back((t * d).cast<float>());
      c.time.push_back(0.1 * col / cols);
    }
  }
  return c;
}

}  // namespace

TEST(Features, CornersOfASquareRoomAreTheEdges) {
  const int rows = 4, cols = 1024;
  const common::PointCloud room = squareRoom(rows, cols);
  FeatureConfig f;
  f.edges_per_sector = 2;
  f.sectors = 4;
  const odometry::FeatureSet set = extractFeatures(room, f);
  EXPECT_EQ(set.usable_points, static_cast<size_t>(rows * cols));
  EXPECT_EQ(set.lines, 4u);
  EXPECT_EQ(set.lines_with_edges, 4u);
  // Every edge is one of the 4 vertical corners (|x| = |y| = 5), within 2 columns
  // of the corner azimuth (0.03 m at 7 m).
  ASSERT_GE(set.edges.size(), 16u);
  for (const Eigen::Vector3f& e : set.edges) {
    EXPECT_NEAR(std::abs(e.x()), 5.0, 0.1) << e.transpose();
    EXPECT_NEAR(std::abs(e.y()), 5.0, 0.1) << e.transpose();
  }
  // Neighbour suppression: never two edges of one line at the same corner.
  EXPECT_LE(set.edges.size(), 4u * rows);
  EXPECT_EQ(set.edge_times.size(), set.edges.size());
}

TEST(Features, CurvatureIsZeroOnALineAndLargeOnACorner) {
  std::vector<Eigen::Vector3f> line;
  for (int i = -5; i <= 5; ++i) line.emplace_back(10.0f, 0.1f * i, 0.0f);
  EXPECT_NEAR(odometry::curvature(line, 5, 5), 0.0, 1e-7);
  std::vector<Eigen::Vector3f> corner;
  for (int i = 5; i >= 1; --i) corner.emplace_back(5.0f, 5.0f - 0.1f * i, 0.0f);
  corner.emplace_back(5.0f, 5.0f, 0.0f);
  for (int i = 1; i <= 5; ++i) corner.emplace_back(5.0f - 0.1f * i, 5.0f, 0.0f);
  // |sum| = |(-1.5, -1.5)| = 2.12 m over 10 neighbours and a range of 7.07 m.
  EXPECT_NEAR(odometry::curvature(corner, 5, 5), 2.1213 / (10 * 7.0711), 1e-4);
}

TEST(Features, RangesRobotRadiusAndInvalidPointsAreDropped) {
  common::PointCloud room = squareRoom(2, 512);
  for (size_t i = 0; i < room.size(); i += 2) room.points[i].setConstant(NAN);
  FeatureConfig f;
  f.r_max = 5.5;  // only the middle of each wall is nearer than 5.5 m
  const odometry::FeatureSet set = extractFeatures(room, f);
  EXPECT_LT(set.usable_points, room.size() / 2);
  EXPECT_GT(set.usable_points, 0u);
  EXPECT_TRUE(set.edges.empty());  // the corners are beyond r_max
  f.r_max = 80;
  f.robot_radius = 10;
  EXPECT_EQ(extractFeatures(room, f).usable_points, 0u);
  EXPECT_EQ(extractFeatures(common::PointCloud(), f).usable_points, 0u);
}

TEST(Features, OcclusionBoundariesDoNotMakeEdges) {
  // A pole 2 m in front of a wall at 10 m: the wall points next to the pole lie
  // on an occlusion boundary and must not be taken as edges.
  common::PointCloud c;
  c.width = 400;
  c.height = 1;
  for (int i = 0; i < 400; ++i) {
    const double az = -0.4 + 0.8 * i / 400;
    const bool pole = i >= 195 && i < 205;
    const double x = pole ? 2.0 : 10.0;
    c.points.emplace_back(x, x * std::tan(az), 0.0f);
  }
  FeatureConfig f;
  f.sectors = 1;
  f.edges_per_sector = 10;
  const odometry::FeatureSet set = extractFeatures(c, f);
  for (const Eigen::Vector3f& e : set.edges) EXPECT_LT(e.x(), 5.0) << e.transpose();
}
