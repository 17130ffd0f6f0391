// Ray-mesh intersection and occlusion (mesh::RayQuery) on a unit cube.

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/mesh/ray_query.h"
#include "hull_modelling/sim/basic_worlds.h"

using namespace hull_modelling;

namespace {

// The cube [0, 1]^3 with outward normals.
common::TriangleMesh cube() {
  sim::WorldPart p;
  const auto m = sim::Material::kHull;
  sim::addQuad(p, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}, m);
  sim::addQuad(p, {0, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, 0}, m);
  sim::addQuad(p, {0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0}, m);
  sim::addQuad(p, {1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}, m);
  sim::addQuad(p, {0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}, m);
  sim::addQuad(p, {0, 1, 0}, {0, 1, 1}, {1, 1, 1}, {1, 1, 0}, m);
  return p.mesh;
}

}  // namespace

TEST(RayQuery, FirstHitDistanceAndNormalFacingTheRay) {
  const mesh::RayQuery q(cube());
  EXPECT_EQ(q.triangleCount(), 12u);
  const mesh::MeshHit h = q.intersect({0.3, 0.6, 5}, {0, 0, -1});
  ASSERT_TRUE(h.found());
  EXPECT_NEAR(h.distance, 4.0, 1e-6);
  EXPECT_TRUE(h.point.isApprox(Eigen::Vector3d(0.3, 0.6, 1), 1e-6));
  EXPECT_TRUE(h.normal.isApprox(Eigen::Vector3d::UnitZ(), 1e-6));
  EXPECT_LT(h.triangle, 2u);  // the top face
  // From inside, the normal still faces the ray's origin.
  const mesh::MeshHit in = q.intersect({0.5, 0.5, 0.5}, {1, 0, 0});
  ASSERT_TRUE(in.found());
  EXPECT_NEAR(in.distance, 0.5, 1e-6);
  EXPECT_TRUE(in.normal.isApprox(-Eigen::Vector3d::UnitX(), 1e-6));
  // A non-unit direction: distances in its units.
  EXPECT_NEAR(q.intersect({0.3, 0.6, 5}, {0, 0, -2}).distance, 2.0, 1e-6);
  // Limits, misses and non-finite rays.
  EXPECT_FALSE(q.intersect({0.3, 0.6, 5}, {0, 0, -1}, 0.0, 3.9).found());
  EXPECT_FALSE(q.intersect({0.3, 0.6, 5}, {0, 0, 1}).found());
  EXPECT_FALSE(q.intersect({2, 2, 5}, {0, 0, -1}).found());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(q.intersect({nan, 0, 5}, {0, 0, -1}).found());
  EXPECT_FALSE(q.intersect({0.3, 0.6, 5}, {0, 0, 0}).found());
}

TEST(RayQuery, OcclusionStopsShortOfTheTarget) {
  const mesh::RayQuery q(cube());
  // Targets on the top face are seen from above, those on the bottom are not;
  // one beside the cube is seen; one nearer than the margin is never blocked.
  const std::vector<Eigen::Vector3f> targets = {{0.5f, 0.5f, 1.0f}, {0.5f, 0.5f, 0.0f},
                                                {3.0f, 0.5f, 0.0f}, {0.5f, 0.5f, 4.995f},
                                                {0.2f, 0.9f, 1.0f}, {0.999f, 0.5f, 0.5f}};
  std::vector<uint8_t> blocked;
  q.occluded({0.5f, 0.5f, 5.0f}, targets, 0.01f, &blocked);
  ASSERT_EQ(blocked.size(), targets.size());
  EXPECT_EQ(blocked, (std::vector<uint8_t>{0, 1, 0, 0, 0, 1}));
  // Many targets: the batches agree with single rays.
  std::vector<Eigen::Vector3f> many;
  for (int i = 0; i < 1000; ++i) {
    many.emplace_back(-1.0f + 0.003f * i, 0.5f, (i % 2) ? 0.0f : 1.0f);
  }
  q.occluded({0.5f, 0.5f, 5.0f}, many, 0.01f, &blocked);
  for (size_t i = 0; i < many.size(); ++i) {
    const Eigen::Vector3d o(0.5, 0.5, 5.0);
    const Eigen::Vector3d d = many[i].cast<double>() - o;
    const mesh::MeshHit h = q.intersect(o, d.normalized(), 0.0, d.norm() - 0.01);
    EXPECT_EQ(blocked[i] != 0, h.found()) << i;
  }
}

TEST(RayQuery, BadMeshesAreRefused) {
  EXPECT_THROW(mesh::RayQuery{common::TriangleMesh()}, std::invalid_argument);
  common::TriangleMesh broken = cube();
  broken.triangles.emplace_back(0, 1, 99);
  EXPECT_THROW(mesh::RayQuery{broken}, common::FormatError);
}
