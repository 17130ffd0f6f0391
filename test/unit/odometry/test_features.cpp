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

namespace {

// An organized sweep (32 rows over +/-15 deg, 360 columns) of a wall at x = 6 m
// (azimuths within 45 deg of +x) up to z = 1 m, with a background at x = 30 m
// above it on one half and sky on the other, and a floor at z = -1.5 m seen
// up to 20 m elsewhere.
common::PointCloud wallAndFloor() {
  const int rows = 32, cols = 360;
  common::PointCloud c;
  c.width = cols;
  c.height = rows;
  const Eigen::Vector3f none = Eigen::Vector3f::Constant(NAN);
  for (int r = 0; r < rows; ++r) {
    const double el = (15.0 - 30.0 * r / (rows - 1)) * M_PI / 180;
    for (int col = 0; col < cols; ++col) {
      const double az = M_PI - 2 * M_PI * col / cols;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
      Eigen::Vector3f p = none;
      if (std::abs(az) < M_PI / 4 && 6.0 / d.x() * d.z() >= -1.5) {
        const Eigen::Vector3d wall = 6.0 / d.x() * d;
        const Eigen::Vector3d far = 30.0 / d.x() * d;
        if (wall.z() <= 1.0) {
          p = wall.cast<float>();
        } else if (az > 0) {
          p = far.cast<float>();
        }
      } else if (d.z() < 0 && -1.5 / d.z() < 20.0) {
        p = (-1.5 / d.z() * d).cast<float>();
      }
      c.points.push_back(p);
      c.time.push_back(0.1 * col / cols);
    }
  }
  return c;
}

}  // namespace

TEST(Features, TopEdgesLieOnTheTopOfSteepSurfacesOnly) {
  const common::PointCloud scene = wallAndFloor();
  FeatureConfig f;
  f.planes = false;
  f.curvature_threshold = 1e9;  // no edges along the lines: only the tops
  f.top_edges_per_sector = 0;
  const size_t none = extractFeatures(scene, f).edges.size();
  EXPECT_EQ(none, 0u);
  f.top_edges_per_sector = 5;
  const odometry::FeatureSet set = extractFeatures(scene, f);
  // 89 wall columns span two of the six sectors (each column's top is a
  // candidate, the sky half and the background half alike): 5 picks in each.
  ASSERT_EQ(set.edges.size(), 10u);
  ASSERT_EQ(set.edge_times.size(), set.edges.size());
  ASSERT_EQ(set.edge_lines.size(), set.edges.size());
  int above_background = 0;
  double mean_z = 0.0;
  for (size_t i = 0; i < set.edges.size(); ++i) {
    const Eigen::Vector3f& e = set.edges[i];
    // On the wall, half a row step above its last return: within half a row
    // (1 deg, 0.15 m at 8.5 m) of its top.
    EXPECT_NEAR(e.x(), 6.0, 1e-4) << e.transpose();
    EXPECT_NEAR(e.z(), 1.0, 0.075) << e.transpose();
    mean_z += e.z() / set.edges.size();
    above_background += e.y() > 0;
    // The line is the row of the last return, within half a row of the edge.
    const double el = std::asin(e.z() / e.norm()) * 180 / M_PI;
    EXPECT_NEAR(15.0 - 30.0 * set.edge_lines[i] / 31, el, 0.51);
    EXPECT_NEAR(set.edge_times[i], 0.1 * (M_PI - std::atan2(e.y(), e.x())) / (2 * M_PI), 1e-3);
  }
  EXPECT_NEAR(mean_z, 1.0, 0.03);  // the last returns alone are 0.05 m low on average

  // Every candidate: one top per wall column (89), none where a return is missing
  // in the middle of the wall (a dropout) nor on the floor.
  f.top_edges_per_sector = 1000;
  common::PointCloud holed = scene;
  holed.points[20 * holed.width + 180].setConstant(NAN);  // row 20: z = -0.46 m on the wall
  for (const common::PointCloud* cloud : std::vector<const common::PointCloud*>{&scene, &holed}) {
    const odometry::FeatureSet all = extractFeatures(*cloud, f);
    EXPECT_EQ(all.edges.size(), 89u);
    for (const Eigen::Vector3f& e : all.edges) EXPECT_NEAR(e.z(), 1.0, 0.075) << e.transpose();
  }
  EXPECT_GT(above_background, 0);  // a farther background above still makes a top
  EXPECT_LT(above_background, 10);
}
