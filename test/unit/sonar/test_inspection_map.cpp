// The inspection map: a voxel only at N points, the coverage of a known plane,
// the dense cloud's bound, and the files it writes.

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/sonar/inspection_map.h"

using namespace hull_modelling;

namespace {

// A 1 m x 1 m plane z = 0.05 (mid-voxel at 0.1 m) sampled every `step` m.
std::vector<Eigen::Vector3f> plane(float step) {
  std::vector<Eigen::Vector3f> out;
  const int n = static_cast<int>(std::lround(1.0f / step));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) out.emplace_back((i + 0.5f) * step, (j + 0.5f) * step, 0.05f);
  }
  return out;
}

}  // namespace

TEST(InspectionMap, AVoxelAppearsOnlyAtNPoints) {
  sonar::InspectionMapConfig c;
  EXPECT_EQ(c.minPoints(), 5);  // 0.1 m / 2 cm
  c.resolution = 0.02;
  EXPECT_EQ(c.minPoints(), 2);
  c.resolution = 0.1;
  c.min_points = 3;
  sonar::InspectionMap map(c);
  const Eigen::Vector3f p(0.03f, 0.07f, -0.02f);
  EXPECT_EQ(map.add({p, p}), 0u);
  EXPECT_EQ(map.occupiedCount(), 0u);
  EXPECT_EQ(map.add({p, Eigen::Vector3f(0.5f, 0.5f, 0.5f)}), 1u);
  ASSERT_EQ(map.occupiedCount(), 1u);
  const std::vector<sonar::OccupiedVoxel> v = map.occupiedVoxels();
  ASSERT_EQ(v.size(), 1u);
  // The voxel [0, 0.1) x [0, 0.1) x [-0.1, 0).
  EXPECT_NEAR(v[0].centre.x(), 0.05f, 1e-6);
  EXPECT_NEAR(v[0].centre.y(), 0.05f, 1e-6);
  EXPECT_NEAR(v[0].centre.z(), -0.05f, 1e-6);
  EXPECT_EQ(v[0].hits, 3u);
  map.add({p});
  EXPECT_EQ(map.occupiedCount(), 1u);  // counted once
  EXPECT_EQ(map.occupiedVoxels()[0].hits, 4u);
}

TEST(InspectionMap, CoverageOfAKnownPlaneAndABoundedCloud) {
  sonar::InspectionMap map;
  const std::vector<Eigen::Vector3f> points = plane(0.01f);
  map.add(points);
  EXPECT_EQ(map.occupiedCount(), 100u);
  EXPECT_NEAR(map.coverageArea(), 1.0, 1e-9);
  // One mean point per 2 cm cell.
  const common::PointCloud cloud = map.cloud();
  EXPECT_EQ(cloud.size(), 2500u);
  map.add(points);  // seen again: nothing grows
  EXPECT_EQ(map.cloud().size(), 2500u);
  EXPECT_EQ(map.occupiedCount(), 100u);
  EXPECT_EQ(map.pointsAdded(), 2 * points.size());
  for (const Eigen::Vector3f& q : map.cloud().points) EXPECT_NEAR(q.z(), 0.05f, 1e-6);
}

TEST(InspectionMap, NonFiniteAndOutOfRangePointsAreSkipped) {
  sonar::InspectionMapConfig c;
  c.min_points = 1;
  sonar::InspectionMap map(c);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  map.add({Eigen::Vector3f(nan, 0, 0), Eigen::Vector3f(1e7f, 0, 0), Eigen::Vector3f(1, 2, 3)});
  EXPECT_EQ(map.pointsAdded(), 1u);
  EXPECT_EQ(map.occupiedCount(), 1u);
  map.reset();
  EXPECT_EQ(map.occupiedCount(), 0u);
  EXPECT_EQ(map.cloud().size(), 0u);
  EXPECT_TRUE(map.occupiedVoxels().empty());
}

TEST(InspectionMap, WritesAnOctomapAndAPlyTheirToolsRead) {
  sonar::InspectionMap map;
  map.add(plane(0.01f));
  const std::string bt = ::testing::TempDir() + "/inspection_map.bt";
  const std::string ply = ::testing::TempDir() + "/sonar_cloud.ply";
  map.writeOctomap(bt);
  map.writeCloud(ply);
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(bt));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.1);
  size_t occupied = 0;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (tree.isNodeOccupied(*it)) {
      occupied += static_cast<size_t>(std::pow(8, tree.getTreeDepth() - it.getDepth()));
    }
  }
  EXPECT_EQ(occupied, 100u);
  EXPECT_EQ(common::readPly(ply).vertices.size(), 2500u);
  EXPECT_THROW(map.writeOctomap("/nonexistent/folder/map.bt"), common::IoError);
}
