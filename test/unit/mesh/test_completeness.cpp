#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "hull_modelling/mesh/completeness.h"

using namespace hull_modelling;

namespace {

// The square [x0, x1] x [0, 1] at z = 0, two triangles.
common::TriangleMesh square(float x0 = 0.0f, float x1 = 1.0f) {
  common::TriangleMesh m;
  m.vertices.push_back(Eigen::Vector3f(x0, 0, 0));
  m.vertices.push_back(Eigen::Vector3f(x1, 0, 0));
  m.vertices.push_back(Eigen::Vector3f(x1, 1, 0));
  m.vertices.push_back(Eigen::Vector3f(x0, 1, 0));
  m.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  return m;
}

}  // namespace

TEST(Completeness, SamplesSpreadUniformlyOverTheArea) {
  const std::vector<mesh::SurfaceSample> s = mesh::sampleSurface(square(), 0.05f);
  // Two triangles of 0.5 m^2, 200 samples each.
  ASSERT_EQ(s.size(), 400u);
  size_t left = 0, low = 0;
  for (const mesh::SurfaceSample& p : s) {
    EXPECT_GE(p.point.x(), 0.0f);
    EXPECT_LE(p.point.x(), 1.0f);
    EXPECT_GE(p.point.y(), 0.0f);
    EXPECT_LE(p.point.y(), 1.0f);
    EXPECT_EQ(p.point.z(), 0.0f);
    EXPECT_FALSE(std::isfinite(p.range));
    left += p.point.x() < 0.5f;
    low += p.point.y() < 0.5f;
  }
  // Binomial(400, 0.5): standard deviation 10.
  EXPECT_NEAR(static_cast<double>(left), 200.0, 40.0);
  EXPECT_NEAR(static_cast<double>(low), 200.0, 40.0);
  EXPECT_THROW(mesh::sampleSurface(square(), 0.0f), std::invalid_argument);
}

TEST(Completeness, ASampleIsSeenFromTheLeastRangeOfAPointWithinTheRadius) {
  const common::TriangleMesh ref = square();
  mesh::SeenSurface seen(ref, 0.05f, 0.1f);
  EXPECT_EQ(seen.seenCount(), 0u);
  const Eigen::Vector3f p(0.5f, 0.5f, 0.02f);
  seen.add(p, 10.0f);
  seen.add(Eigen::Vector3f(0.5f, 0.5f, 0.5f), 1.0f);  // 0.5 m off the surface
  seen.add(Eigen::Vector3f(NAN, 0.5f, 0.0f), 1.0f);   // not a point
  seen.add(Eigen::Vector3f(0.5f, 0.5f, 0.0f), NAN);   // no range
  seen.add(Eigen::Vector3f(1e9f, 0.0f, 0.0f), 1.0f);  // far away
  // By brute force: the samples within 0.1 m of p.
  size_t expected = 0;
  for (const mesh::SurfaceSample& s : mesh::sampleSurface(ref, 0.05f)) {
    expected += (s.point - p).norm() <= 0.1f;
  }
  ASSERT_GT(expected, 5u);
  EXPECT_EQ(seen.seenCount(), expected);
  for (const mesh::SurfaceSample& s : seen.seenSamples()) {
    EXPECT_LE((s.point - p).norm(), 0.1f);
    EXPECT_EQ(s.range, 10.0f);
  }
  seen.add(p, 5.0f);
  seen.add(p, 20.0f);
  for (const mesh::SurfaceSample& s : seen.seenSamples()) EXPECT_EQ(s.range, 5.0f);
  EXPECT_EQ(seen.seenCount(), expected);
}

TEST(Completeness, BySamplesWithinFiveCentimetresOfAPointByDefault) {
  // The benches' definition of a seen sample: a return within 5 cm. A point
  // 7 cm off the square sees nothing; one 2 cm off sees the samples within
  // 5 cm of it, counted by brute force.
  const common::TriangleMesh ref = square();
  mesh::SeenSurface seen(ref);
  seen.add(Eigen::Vector3f(0.5f, 0.5f, 0.07f), 10.0f);
  EXPECT_EQ(seen.seenCount(), 0u);
  const Eigen::Vector3f p(0.3f, 0.6f, 0.02f);
  seen.add(p, 10.0f);
  size_t expected = 0;
  for (const mesh::SurfaceSample& s : mesh::sampleSurface(ref, 0.05f)) {
    expected += (s.point - p).norm() <= 0.05f;
  }
  ASSERT_GT(expected, 0u);
  EXPECT_EQ(seen.seenCount(), expected);
}

TEST(Completeness, ShareOfTheSeenSurfaceNearTheModelByRange) {
  // Two unit squares, the second 5 m above the first; the first seen from 5 m,
  // the second from 25 m, each all over.
  const common::TriangleMesh low = square();
  common::TriangleMesh ref = low;
  for (const Eigen::Vector3f& v : low.vertices.points) {
    ref.vertices.push_back(v + Eigen::Vector3f(0, 0, 5));
  }
  for (const Eigen::Vector3i& t : low.triangles)
    ref.triangles.push_back(t + Eigen::Vector3i::Constant(4));
  mesh::SeenSurface seen(ref, 0.05f, 0.1f);
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 20; ++j) {
      seen.add(Eigen::Vector3f(0.05f * i, 0.05f * j, 0.01f), 5.0f);
      seen.add(Eigen::Vector3f(0.05f * i, 0.05f * j, 5.01f), 25.0f);
    }
  }
  const std::vector<mesh::SurfaceSample> s = seen.seenSamples();
  ASSERT_EQ(s.size(), 800u);
  const std::vector<float> edges = {0.0f, 10.0f, 30.0f, 50.0f};
  // A model of the low square only.
  std::vector<mesh::RangeBand> b = mesh::completenessByRange(s, low, 0.05f, edges);
  ASSERT_EQ(b.size(), 4u);
  EXPECT_EQ(b[0].seen, 400u);
  EXPECT_EQ(b[0].covered, 400u);
  EXPECT_DOUBLE_EQ(b[0].fraction(), 1.0);
  EXPECT_EQ(b[1].seen, 400u);
  EXPECT_EQ(b[1].covered, 0u);
  EXPECT_EQ(b[2].seen, 0u);
  EXPECT_DOUBLE_EQ(b[2].fraction(), 0.0);
  EXPECT_EQ(b[3].seen, 800u);
  EXPECT_DOUBLE_EQ(b[3].fraction(), 0.5);
  // The same model 4.96 m higher, within the tolerance of the high one.
  const Eigen::Isometry3d up(Eigen::Translation3d(0.0, 0.0, 4.96));
  b = mesh::completenessByRange(s, low, 0.05f, edges, up);
  EXPECT_EQ(b[0].covered, 0u);
  EXPECT_EQ(b[1].covered, 400u);
  // 4.9 m: beyond it.
  b = mesh::completenessByRange(s, low, 0.05f, edges,
                                Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 4.9)));
  EXPECT_EQ(b[3].covered, 0u);
  // No model: nothing covered; bands must increase.
  b = mesh::completenessByRange(s, common::TriangleMesh(), 0.05f, edges);
  EXPECT_EQ(b[3].covered, 0u);
  EXPECT_THROW(mesh::completenessByRange(s, ref, 0.05f, {0.0f, 10.0f, 10.0f}),
               std::invalid_argument);
}
