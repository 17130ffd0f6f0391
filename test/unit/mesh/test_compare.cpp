// Model comparison: distances against analytic shapes, statistics on a
// hand-computed case, cropping and the parsing of command-line values.

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "hull_modelling/mesh/compare.h"

using namespace hull_modelling;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// The square [-s, s]^2 in the plane z = 0, split into n x n cells.
common::TriangleMesh planeMesh(double s, int n) {
  common::TriangleMesh m;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      m.vertices.push_back(Eigen::Vector3f(static_cast<float>(-s + 2 * s * i / n),
                                           static_cast<float>(-s + 2 * s * j / n), 0.f));
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      m.triangles.emplace_back(a, a + 1, a + n + 2);
      m.triangles.emplace_back(a, a + n + 2, a + n + 1);
    }
  }
  return m;
}

/// An icosphere of radius r around c, subdivided `levels` times.
common::TriangleMesh sphereMesh(double r, const Eigen::Vector3d& c, int levels) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int a = middle(tri[0], tri[1]), b = middle(tri[1], tri[2]), d = middle(tri[2], tri[0]);
      next.emplace_back(tri[0], a, d);
      next.emplace_back(tri[1], b, a);
      next.emplace_back(tri[2], d, b);
      next.emplace_back(a, b, d);
    }
    f = next;
  }
  common::TriangleMesh m;
  for (const auto& p : v) m.vertices.push_back((c + r * p).cast<float>());
  m.triangles = f;
  return m;
}

}  // namespace

TEST(CompareDistances, MatchPointToPlaneDistances) {
  const common::TriangleMesh plane = planeMesh(10.0, 4);
  const mesh::ClosestPointQuery query(plane);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-9.0, 9.0), h(-2.0, 2.0);
  std::vector<Eigen::Vector3f> points;
  std::vector<double> expected;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3f p(static_cast<float>(xy(rng)), static_cast<float>(xy(rng)),
                            static_cast<float>(h(rng)));
    points.push_back(p);
    expected.push_back(std::abs(static_cast<double>(p.z())));
  }
  // Beyond the plane's edge the closest point is on the border: (12, 0, 3) -> sqrt(4 + 9).
  points.emplace_back(12.f, 0.f, 3.f);
  expected.push_back(std::sqrt(13.0));
  size_t calls = 0;
  const std::vector<double> d =
      mesh::measureDistances(query, points, kInf, 2, [&](size_t, size_t) { ++calls; });
  ASSERT_EQ(d.size(), points.size());
  EXPECT_GE(calls, 1u);
  for (size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d[i], expected[i], 1e-6) << i;

  // Beyond max_distance nothing is measured.
  const std::vector<double> limited = mesh::measureDistances(query, points, 1.0, 2);
  for (size_t i = 0; i < d.size(); ++i) {
    if (expected[i] < 0.999) {
      EXPECT_NEAR(limited[i], expected[i], 1e-6);
    } else if (expected[i] > 1.001) {
      EXPECT_TRUE(std::isinf(limited[i]));
    }
  }
}

TEST(CompareDistances, MatchPointToSphereDistancesWithinTheFacetSag) {
  const double radius = 5.0;
  const Eigen::Vector3d centre(1.0, -2.0, 3.0);
  const common::TriangleMesh sphere = sphereMesh(radius, centre, 5);
  // The facets lie inside the sphere, at most `sag` below it.
  double sag = 0.0;
  for (const auto& t : sphere.triangles) {
    const Eigen::Vector3d a = sphere.vertices.points[t[0]].cast<double>() - centre;
    const Eigen::Vector3d b = sphere.vertices.points[t[1]].cast<double>() - centre;
    const Eigen::Vector3d c = sphere.vertices.points[t[2]].cast<double>() - centre;
    sag = std::max(sag, radius - std::abs((b - a).cross(c - a).normalized().dot(a)));
  }
  ASSERT_LT(sag, 0.01);
  const mesh::ClosestPointQuery query(sphere);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> rr(1.0, 9.0);
  std::vector<Eigen::Vector3f> points;
  std::vector<double> expected;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const double r = rr(rng);
    points.push_back((centre + r * dir).cast<float>());
    expected.push_back(std::abs(r - radius));
  }
  const std::vector<double> d = mesh::measureDistances(query, points, kInf, 2);
  for (size_t i = 0; i < d.size(); ++i) {
    EXPECT_NEAR(d[i], expected[i], sag + 1e-5) << i;
  }
}

TEST(CompareStatistics, MatchAHandComputedCase) {
  const std::vector<double> d = {0.3, 0.1, 2.0, 0.5, 0.9, 0.2, 0.7, 0.4, 0.8, 0.6, kInf};
  const mesh::DistanceStats s = mesh::computeStatistics(d, {3.0, 0.5, 1.0}, 4, 3.0);
  EXPECT_EQ(s.points, 11u);
  EXPECT_EQ(s.measured, 10u);
  ASSERT_EQ(s.thresholds.size(), 3u);

  const mesh::ThresholdStats& a = s.thresholds[0];  // sorted: 0.5 first
  EXPECT_DOUBLE_EQ(a.threshold, 0.5);
  EXPECT_EQ(a.kept, 5u);  // 0.1 .. 0.5: the threshold itself is kept
  EXPECT_NEAR(a.fraction, 0.5, 1e-12);
  EXPECT_NEAR(a.mean, 0.3, 1e-12);
  EXPECT_NEAR(a.stddev, std::sqrt(0.02), 1e-12);  // population: 0.1 / 5
  EXPECT_NEAR(a.median, 0.3, 1e-12);
  EXPECT_NEAR(a.rms, std::sqrt(0.11), 1e-12);
  EXPECT_NEAR(a.max, 0.5, 1e-12);

  const mesh::ThresholdStats& b = s.thresholds[1];
  EXPECT_EQ(b.kept, 9u);
  EXPECT_NEAR(b.mean, 0.5, 1e-12);
  EXPECT_NEAR(b.stddev, std::sqrt(0.6 / 9.0), 1e-12);
  EXPECT_NEAR(b.median, 0.5, 1e-12);
  EXPECT_NEAR(b.rms, std::sqrt(2.85 / 9.0), 1e-12);

  const mesh::ThresholdStats& c = s.thresholds[2];
  EXPECT_EQ(c.kept, 10u);
  EXPECT_NEAR(c.fraction, 1.0, 1e-12);
  EXPECT_NEAR(c.mean, 0.65, 1e-12);
  EXPECT_NEAR(c.stddev, std::sqrt(0.2625), 1e-12);
  EXPECT_NEAR(c.median, 0.5, 1e-12);  // the lower middle of 10 values
  EXPECT_NEAR(c.rms, std::sqrt(0.685), 1e-12);
  EXPECT_EQ(s.all.kept, 10u);
  EXPECT_NEAR(s.all.mean, 0.65, 1e-12);

  const mesh::Histogram& h = s.histogram;
  ASSERT_EQ(h.counts.size(), 4u);
  EXPECT_NEAR(h.binWidth(), 0.75, 1e-12);
  EXPECT_EQ(h.counts[0], 7u);  // 0.1 .. 0.7
  EXPECT_EQ(h.counts[1], 2u);  // 0.8, 0.9
  EXPECT_EQ(h.counts[2], 1u);  // 2.0
  EXPECT_EQ(h.counts[3], 0u);
  EXPECT_EQ(h.overflow, 0u);

  const std::string table = mesh::formatTable(s);
  EXPECT_NE(table.find("Threshold (m) | Average Distance (m) | Standard Deviation (m)"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("0.5           |               0.3000 |                 0.1414"),
            std::string::npos)
      << table;
  const std::string hist = mesh::formatHistogram(h, 14);
  EXPECT_NE(hist.find("0.000 -    0.750 m |          7 | ##############\n"), std::string::npos)
      << hist;
}

TEST(CompareStatistics, HandleNoPointsAndRejectBadThresholds) {
  const mesh::DistanceStats s = mesh::computeStatistics({kInf, kInf}, {1.0});
  EXPECT_EQ(s.measured, 0u);
  EXPECT_EQ(s.thresholds[0].kept, 0u);
  EXPECT_EQ(s.thresholds[0].mean, 0.0);
  EXPECT_THROW(mesh::computeStatistics({1.0}, {-1.0}), std::invalid_argument);
  EXPECT_THROW(mesh::computeStatistics({1.0}, {std::nan("")}), std::invalid_argument);
  EXPECT_THROW(mesh::computeStatistics({1.0}, {1.0}, 0), std::invalid_argument);
}

TEST(CompareCrop, KeepsThePointsAndTrianglesOfTheBox) {
  common::PointCloud cloud;
  for (int i = 0; i < 10; ++i) cloud.push_back(Eigen::Vector3f(i + 0.5f, 0.5f, 0.5f));
  cloud.intensity.assign(10, 0.f);
  for (int i = 0; i < 10; ++i) cloud.intensity[i] = static_cast<float>(i);
  const common::PointCloud kept = mesh::cropCloud(
      cloud, Eigen::AlignedBox3d(Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(5, 1, 1)));
  ASSERT_EQ(kept.size(), 3u);  // x = 2.5, 3.5, 4.5
  EXPECT_FLOAT_EQ(kept.points[0].x(), 2.5f);
  EXPECT_FLOAT_EQ(kept.intensity[2], 4.f);

  const common::TriangleMesh plane = planeMesh(10.0, 10);  // 2 m cells, 200 triangles
  const common::TriangleMesh part = mesh::cropMesh(
      plane, Eigen::AlignedBox3d(Eigen::Vector3d(0.5, 0.5, -1), Eigen::Vector3d(3.5, 1.5, 1)));
  // Cells x in [0, 2] and [2, 4], y in [0, 2]: 4 triangles, 6 vertices (some
  // triangles of the cells only touch the box with their bounding box).
  EXPECT_EQ(part.triangles.size(), 4u);
  EXPECT_EQ(part.vertices.size(), 6u);
  part.validate();

  const Eigen::AlignedBox3d a(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(4, 4, 4));
  const Eigen::AlignedBox3d b(Eigen::Vector3d(3, -1, 1), Eigen::Vector3d(10, 2, 2));
  const Eigen::AlignedBox3d s = mesh::sharedRegion(a, b, 0.5);
  EXPECT_TRUE(s.min().isApprox(Eigen::Vector3d(2.5, -0.5, 0.5)));
  EXPECT_TRUE(s.max().isApprox(Eigen::Vector3d(4.5, 2.5, 2.5)));
  const Eigen::AlignedBox3d far(Eigen::Vector3d(20, 20, 20), Eigen::Vector3d(21, 21, 21));
  EXPECT_TRUE(mesh::sharedRegion(a, far, 0.5).isEmpty());
}

TEST(CompareModels, CropsToTheSharedRegionAndTheBox) {
  const common::TriangleMesh plane = planeMesh(5.0, 10);  // [-5, 5]^2, 1 m cells
  common::PointCloud ref;
  // Every 0.5 m along x in [-7.5, 7.5] at y = 0.25: 0.2 m above the plane, but
  // 0.3 m below it for x in [0, 2].
  for (int i = 0; i <= 30; ++i) {
    const float x = -7.5f + 0.5f * i;
    ref.push_back(Eigen::Vector3f(x, 0.25f, x >= 0.f && x <= 2.f ? -0.3f : 0.2f));
  }
  mesh::CompareConfig config;
  config.align = false;
  config.region_margin = 0.35;  // the flat model's box must reach z = -0.3
  config.thresholds = {0.25, 1.0};
  const mesh::CompareResult r = mesh::compareModels(plane, ref, config);
  // The shared region is x in [-5.35, 5.35]: the 21 points from -5 to 5.
  EXPECT_EQ(r.reference.size(), 21u);
  EXPECT_NEAR(r.region.min().x(), -5.35, 1e-6);
  EXPECT_NEAR(r.region.max().x(), 5.35, 1e-6);
  EXPECT_EQ(r.reference_points, 31u);
  ASSERT_EQ(r.stats.thresholds.size(), 2u);
  EXPECT_EQ(r.stats.thresholds[0].kept, 16u);  // 0.2 m above
  EXPECT_NEAR(r.stats.thresholds[0].mean, 0.2, 1e-6);
  EXPECT_EQ(r.stats.thresholds[1].kept, 21u);
  EXPECT_NEAR(r.stats.thresholds[1].mean, (16 * 0.2 + 5 * 0.3) / 21.0, 1e-6);

  config.crop = Eigen::AlignedBox3d(Eigen::Vector3d(0, -1, -1), Eigen::Vector3d(3, 1, 1));
  const mesh::CompareResult c = mesh::compareModels(plane, ref, config);
  EXPECT_EQ(c.reference.size(), 7u);          // x = 0, 0.5, ..., 3
  EXPECT_EQ(c.stats.thresholds[0].kept, 2u);  // x = 2.5 and 3 are 0.2 m above
  EXPECT_NEAR(c.stats.thresholds[1].mean, (2 * 0.2 + 5 * 0.3) / 7.0, 1e-6);
  EXPECT_LT(c.compared_triangles, plane.triangles.size());
  for (const auto& p : c.reference.points) EXPECT_TRUE(config.crop->contains(p.cast<double>()));

  // The written cloud carries the distances.
  const common::PointCloud withd = mesh::withDistances(c.reference, c.distances);
  ASSERT_NE(withd.scalar("distance"), nullptr);
  EXPECT_NEAR(withd.scalar("distance")->values[0], 0.3f, 1e-5f);
  const common::JsonObject j = mesh::toJson(c);
  EXPECT_NE(j.dump().find("\"stddev_kind\": \"population\""), std::string::npos) << j.dump();
}

TEST(CompareModels, RejectsEmptyInputAndDisjointModels) {
  const common::TriangleMesh plane = planeMesh(5.0, 2);
  common::PointCloud ref;
  ref.push_back(Eigen::Vector3f(1.f, 1.f, 0.1f));
  mesh::CompareConfig config;
  config.align = false;
  EXPECT_THROW(mesh::compareModels(common::TriangleMesh(), ref, config), std::invalid_argument);
  common::PointCloud nan_only;
  nan_only.push_back(Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_THROW(mesh::compareModels(plane, nan_only, config), std::invalid_argument);
  common::PointCloud far;
  far.push_back(Eigen::Vector3f(100.f, 100.f, 100.f));
  EXPECT_THROW(mesh::compareModels(plane, far, config), std::invalid_argument);
  config.crop = Eigen::AlignedBox3d(Eigen::Vector3d(50, 50, 50), Eigen::Vector3d(51, 51, 51));
  EXPECT_THROW(mesh::compareModels(plane, ref, config), std::invalid_argument);
}

TEST(CompareParsing, ParsesBoxesThresholdsAndTransforms) {
  const Eigen::AlignedBox3d b = mesh::parseBox("-1, -2,-3,4,5,6");
  EXPECT_TRUE(b.min().isApprox(Eigen::Vector3d(-1, -2, -3)));
  EXPECT_TRUE(b.max().isApprox(Eigen::Vector3d(4, 5, 6)));
  EXPECT_THROW(mesh::parseBox("1,2,3"), std::invalid_argument);
  EXPECT_THROW(mesh::parseBox("0,0,0,1,1,x"), std::invalid_argument);
  EXPECT_THROW(mesh::parseBox("2,0,0,1,1,1"), std::invalid_argument);
  EXPECT_THROW(mesh::parseBox("0,0,0,1,1,inf"), std::invalid_argument);
  EXPECT_EQ(mesh::parseThresholds("3,0.5,1,3"), (std::vector<double>{0.5, 1.0, 3.0}));
  EXPECT_THROW(mesh::parseThresholds("0.5,,1"), std::invalid_argument);
  EXPECT_THROW(mesh::parseThresholds("0.5,-1"), std::invalid_argument);
  EXPECT_THROW(mesh::parseThresholds("nan"), std::invalid_argument);
  EXPECT_THROW(mesh::parseThresholds(""), std::invalid_argument);

  const Eigen::Isometry3d t = mesh::parseTransform("1,2,3,10,-20,30");
  EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  const Eigen::Vector3d rpy = mesh::rollPitchYaw(t.linear()) * 180.0 / M_PI;
  EXPECT_TRUE(rpy.isApprox(Eigen::Vector3d(10, -20, 30), 1e-9)) << rpy.transpose();
  const Eigen::Isometry3d m = mesh::parseTransform("0,-1,0,5, 1,0,0,6, 0,0,1,7, 0,0,0,1");
  EXPECT_TRUE((m * Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(5, 7, 7)));
  EXPECT_THROW(mesh::parseTransform("2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1"), std::invalid_argument);
  EXPECT_THROW(mesh::parseTransform("1,2,3"), std::invalid_argument);
}

TEST(CompareStatistics, TheDefaultHistogramEndsAtThe99thPercentile) {
  std::vector<double> d;
  for (int i = 1; i <= 100; ++i) d.push_back(0.01 * i);
  const mesh::DistanceStats s = mesh::computeStatistics(d, {5.0}, 10);
  EXPECT_NEAR(s.histogram.max, 0.99, 1e-12);
  EXPECT_EQ(s.histogram.overflow, 1u);  // 1.00
  size_t total = 0;
  for (size_t c : s.histogram.counts) total += c;
  EXPECT_EQ(total, 99u);
  // Never beyond the largest threshold.
  EXPECT_NEAR(mesh::computeStatistics(d, {0.5}, 10).histogram.max, 0.5, 1e-12);
}
