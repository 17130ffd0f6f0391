#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hull_modelling/mesh/closest_point.h"

namespace hull_modelling {
namespace mesh {
namespace {

// A unit square in z = 0 made of two triangles.
common::TriangleMesh square() {
  common::TriangleMesh m;
  m.vertices.push_back({0, 0, 0});
  m.vertices.push_back({1, 0, 0});
  m.vertices.push_back({1, 1, 0});
  m.vertices.push_back({0, 1, 0});
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

TEST(ClosestPointOnTriangle, RegionsHandComputed) {
  const Eigen::Vector3d a(0, 0, 0), b(2, 0, 0), c(0, 2, 0);
  EXPECT_TRUE(
      closestPointOnTriangle({0.5, 0.5, 3}, a, b, c).isApprox(Eigen::Vector3d(0.5, 0.5, 0)));
  EXPECT_TRUE(closestPointOnTriangle({-1, -1, 0}, a, b, c).isApprox(a));  // vertex region
  EXPECT_TRUE(closestPointOnTriangle({1, -2, 1}, a, b, c).isApprox(Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(closestPointOnTriangle({2, 2, 0}, a, b, c).isApprox(Eigen::Vector3d(1, 1, 0)));
  // Degenerate (collinear) triangle still gives a point on it.
  const Eigen::Vector3d q = closestPointOnTriangle({1, 1, 0}, a, b, Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(q.y(), 0.0, 1e-12);
}

TEST(ClosestPointQuery, PlaneDistancesMatchAnalytic) {
  const common::TriangleMesh m = square();
  ClosestPointQuery query(m);
  EXPECT_EQ(query.triangleCount(), 2u);
  const ClosestPoint c = query.closest({0.25, 0.75, 0.4});
  ASSERT_TRUE(c.found());
  EXPECT_NEAR(c.distance, 0.4, 1e-9);
  EXPECT_TRUE(c.point.isApprox(Eigen::Vector3d(0.25, 0.75, 0)));
  EXPECT_EQ(c.triangle, 1u);
  // Beyond the edge x = 1: distance to the edge.
  EXPECT_NEAR(query.closest({1.3, 0.5, 0.4}).distance, 0.5, 1e-9);
  // Outside max_distance: not found.
  EXPECT_FALSE(query.closest({0.5, 0.5, 2.0}, 1.0).found());
  EXPECT_FALSE(query.closest({NAN, 0.5, 2.0}).found());
}

TEST(ClosestPointQuery, SphereDistancesMatchAnalyticOnManyThreads) {
  // Icosphere-like UV sphere of radius 2: distance from p is |p| - 2 up to the
  // chord error of the tessellation.
  common::TriangleMesh m;
  const int nu = 128, nv = 64;
  const double r = 2.0;
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const double th = M_PI * j / nv, ph = 2 * M_PI * i / nu;
      m.vertices.push_back(Eigen::Vector3f(r * std::sin(th) * std::cos(ph),
                                           r * std::sin(th) * std::sin(ph), r * std::cos(th)));
    }
  }
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const int a = j * nu + i, b = j * nu + (i + 1) % nu, c = a + nu, d = b + nu;
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
    }
  }
  ClosestPointQuery query(m);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-5.f, 5.f);
  std::vector<Eigen::Vector3f> points(20000);
  for (auto& p : points) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
  const std::vector<double> d = query.distances(points, 10.0, 2);
  const std::vector<double> d1 = query.distances(points, 10.0, 1);
  ASSERT_EQ(d.size(), points.size());
  // Chord sagitta of a 2*pi/128 step at r = 2 is about 1.2 mm.
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_NEAR(d[i], std::abs(points[i].cast<double>().norm() - r), 2e-3) << i;
    EXPECT_EQ(d[i], d1[i]);
  }
}

TEST(ClosestPointQuery, RejectsMeshesWithoutTriangles) {
  common::TriangleMesh m;
  m.vertices.push_back({0, 0, 0});
  EXPECT_THROW(ClosestPointQuery q(m), std::invalid_argument);
  common::TriangleMesh bad = square();
  bad.triangles.push_back({0, 1, 7});
  EXPECT_ANY_THROW(ClosestPointQuery q(bad));
}

}  // namespace
}  // namespace mesh
}  // namespace hull_modelling
