#include "hull_modelling/mesh/refine.h"

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/mesh/colour.h"
#include "test_support.h"

using namespace hull_modelling;
using common::TriangleMesh;

namespace {

/// An icosphere of the given radius and centre: 20 * 4^level triangles wound
/// counter-clockwise seen from outside.
TriangleMesh icosphere(int level, double radius = 1.0,
                       const Eigen::Vector3f& centre = Eigen::Vector3f::Zero()) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    const auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                ca = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], ab, ca);
      next.emplace_back(tri[1], bc, ab);
      next.emplace_back(tri[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f = next;
  }
  TriangleMesh m;
  for (const auto& p : v) m.vertices.push_back((p * radius).cast<float>() + centre);
  m.triangles = f;
  return m;
}

/// An n x n grid of vertices in z = 0 with the given spacing, triangles facing +z.
TriangleMesh grid(int n, float spacing) {
  TriangleMesh m;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) m.vertices.push_back({i * spacing, j * spacing, 0.0f});
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.triangles.emplace_back(a, b, d);
      m.triangles.emplace_back(a, d, c);
    }
  }
  return m;
}

/// The triangles whose centroid fails `keep` are removed (vertices stay).
template <typename F>
TriangleMesh withoutFaces(const TriangleMesh& m, const F& remove) {
  TriangleMesh out = m;
  out.triangles.clear();
  for (const auto& t : m.triangles) {
    const Eigen::Vector3f c =
        (m.vertices.points[t[0]] + m.vertices.points[t[1]] + m.vertices.points[t[2]]) / 3.0f;
    if (!remove(c)) out.triangles.push_back(t);
  }
  return out;
}

/// True when every directed edge is used once and its reverse once: a closed,
/// consistently oriented surface.
bool closedAndOriented(const TriangleMesh& m) {
  std::set<std::pair<int, int>> directed;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (!directed.insert({t[k], t[(k + 1) % 3]}).second) return false;
    }
  }
  for (const auto& e : directed) {
    if (!directed.count({e.second, e.first})) return false;
  }
  return true;
}

double signedVolume(const TriangleMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices.points[t[0]].cast<double>();
    const Eigen::Vector3d b = m.vertices.points[t[1]].cast<double>();
    const Eigen::Vector3d c = m.vertices.points[t[2]].cast<double>();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

size_t edgeCount(const TriangleMesh& m) {
  std::set<std::pair<int, int>> edges;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) edges.insert(std::minmax(t[k], t[(k + 1) % 3]));
  }
  return edges.size();
}

double rmsZ(const TriangleMesh& m) {
  double s = 0.0;
  for (const auto& p : m.vertices.points) s += double(p.z()) * p.z();
  return std::sqrt(s / m.vertices.size());
}

mesh::RefineConfig noSteps() {
  mesh::RefineConfig c;
  c.remove_small_components = false;
  c.fill_holes = false;
  c.smoothing = mesh::SmoothingMethod::kNone;
  return c;
}

// The sphere of radius 1 with the cap above z = 0.9 cut away: an opening of
// radius sqrt(1 - 0.81) = 0.436 m, perimeter about 2.7 m.
TriangleMesh sphereWithHole() {
  return withoutFaces(icosphere(4), [](const Eigen::Vector3f& c) { return c.z() > 0.9f; });
}

}  // namespace

TEST(Refine, HoleInSphereIsClosedWithConsistentOrientation) {
  const TriangleMesh holed = sphereWithHole();
  ASSERT_FALSE(closedAndOriented(holed));
  // The border zigzags along the circle of length 2.74 m.
  const std::vector<double> loops = mesh::borderLoopLengths(holed);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_GT(loops[0], 2.0 * M_PI * std::sqrt(1.0 - 0.81));
  EXPECT_LT(loops[0], 4.0);

  mesh::RefineConfig c;
  c.max_hole_perimeter = 4.0;
  mesh::RefineReport report;
  const TriangleMesh filled = mesh::fillHoles(holed, c, &report);
  EXPECT_EQ(report.holes_filled, 1u);
  EXPECT_EQ(report.holesLeftOpen(), 0u);
  EXPECT_GT(report.hole_triangles_added, 10u);
  EXPECT_EQ(filled.triangles.size(), holed.triangles.size() + report.hole_triangles_added);
  EXPECT_TRUE(closedAndOriented(filled));
  EXPECT_TRUE(mesh::borderLoopLengths(filled).empty());
  // A sphere: V - E + F = 2.
  EXPECT_EQ(static_cast<long>(filled.vertices.size()) - static_cast<long>(edgeCount(filled)) +
                static_cast<long>(filled.triangles.size()),
            2);
  // Outward orientation kept (the volume is the ball's, positive), and the
  // faired patch follows the sphere: its vertices lie within 4 cm of it, where a
  // flat lid's centre would be 10 cm off.
  EXPECT_NEAR(signedVolume(filled), 4.0 / 3.0 * M_PI, 0.01 * 4.0 / 3.0 * M_PI);
  // The used vertices come first, in their order, then the patch's.
  std::set<int> used;
  for (const auto& t : holed.triangles) used.insert(t.begin(), t.end());
  ASSERT_EQ(filled.vertices.size(), used.size() + report.hole_vertices_added);
  double worst = 0.0;
  for (size_t i = used.size(); i < filled.vertices.size(); ++i) {
    worst = std::max(worst, std::abs(filled.vertices.points[i].cast<double>().norm() - 1.0));
  }
  EXPECT_GT(report.hole_vertices_added, 5u);
  EXPECT_LT(worst, 0.04);
}

TEST(Refine, HoleLongerThanTheLimitStaysOpen) {
  const TriangleMesh holed = sphereWithHole();
  const double perimeter = mesh::borderLoopLengths(holed).at(0);
  mesh::RefineConfig c;
  c.max_hole_perimeter = 2.0;
  mesh::RefineReport report;
  const TriangleMesh out = mesh::fillHoles(holed, c, &report);
  EXPECT_EQ(report.holes_filled, 0u);
  ASSERT_EQ(report.open_hole_perimeters.size(), 1u);
  EXPECT_NEAR(report.open_hole_perimeters[0], perimeter, 1e-6);
  EXPECT_EQ(out.triangles.size(), holed.triangles.size());
}

TEST(Refine, OpenSurfaceKeepsItsOuterBorderAndClosesItsSmallHole) {
  // A 1.95 m square (border 7.8 m) with one 5 cm cell cut out in the middle.
  const TriangleMesh plane = withoutFaces(grid(40, 0.05f), [](const Eigen::Vector3f& c) {
    return std::abs(c.x() - 0.975f) < 0.025f && std::abs(c.y() - 0.975f) < 0.025f;
  });
  ASSERT_EQ(plane.triangles.size(), 39u * 39u * 2u - 2u);
  mesh::RefineConfig c;
  mesh::RefineReport report;
  const TriangleMesh out = mesh::fillHoles(plane, c, &report);
  EXPECT_EQ(report.holes_filled, 1u);
  ASSERT_EQ(report.open_hole_perimeters.size(), 1u);
  EXPECT_NEAR(report.open_hole_perimeters[0], 4 * 1.95, 1e-4);
  const std::vector<double> loops = mesh::borderLoopLengths(out);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_NEAR(loops[0], 4 * 1.95, 1e-4);
  // The patch is flat and faces +z like its neighbours.
  for (const auto& t : out.triangles) {
    const Eigen::Vector3f n = (out.vertices.points[t[1]] - out.vertices.points[t[0]])
                                  .cross(out.vertices.points[t[2]] - out.vertices.points[t[0]]);
    EXPECT_GT(n.z(), 0.0f);
  }
  for (const auto& p : out.vertices.points) EXPECT_NEAR(p.z(), 0.0f, 1e-5f);
}

TEST(Refine, TheOutlineOfASmallPatchIsNotAHole) {
  // A 20 cm square patch (border 0.8 m) beside the holed plane: its border is
  // short enough, but closing it would double the patch.
  TriangleMesh m = withoutFaces(grid(40, 0.05f), [](const Eigen::Vector3f& c) {
    return std::abs(c.x() - 0.975f) < 0.025f && std::abs(c.y() - 0.975f) < 0.025f;
  });
  const TriangleMesh patch = grid(5, 0.05f);
  const int offset = static_cast<int>(m.vertices.size());
  for (const auto& p : patch.vertices.points) m.vertices.push_back(p + Eigen::Vector3f(5, 0, 0));
  for (const auto& t : patch.triangles)
    m.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  mesh::RefineReport report;
  const TriangleMesh out = mesh::fillHoles(m, mesh::RefineConfig(), &report);
  EXPECT_EQ(report.holes_filled, 1u);
  ASSERT_EQ(report.open_hole_perimeters.size(), 2u);
  EXPECT_NEAR(report.open_hole_perimeters[0], 4 * 1.95, 1e-4);
  EXPECT_NEAR(report.open_hole_perimeters[1], 0.8, 1e-4);
  EXPECT_EQ(out.triangles.size(), m.triangles.size() + report.hole_triangles_added);
}

TEST(Refine, DetachedBlobIsRemovedAndTheMainPartKeptIntact) {
  const TriangleMesh main = icosphere(3);
  const TriangleMesh blob = icosphere(1, 0.05, Eigen::Vector3f(3.0f, 0.0f, 0.0f));
  TriangleMesh both = main;
  const int offset = static_cast<int>(main.vertices.size());
  for (const auto& p : blob.vertices.points) both.vertices.push_back(p);
  for (const auto& t : blob.triangles)
    both.triangles.push_back(t + Eigen::Vector3i::Constant(offset));

  mesh::RefineConfig c;
  mesh::RefineReport report;
  const TriangleMesh out = mesh::removeSmallComponents(both, c, &report);
  EXPECT_EQ(report.components_kept, 1u);
  EXPECT_EQ(report.components_removed, 1u);
  EXPECT_EQ(report.component_triangles_removed, blob.triangles.size());
  EXPECT_NEAR(report.component_area_removed, 4.0 * M_PI * 0.05 * 0.05, 0.2 * 4.0 * M_PI * 0.0025);
  ASSERT_EQ(out.vertices.size(), main.vertices.size());
  ASSERT_EQ(out.triangles.size(), main.triangles.size());
  for (size_t i = 0; i < main.vertices.size(); ++i) {
    EXPECT_EQ(out.vertices.points[i], main.vertices.points[i]);
  }
  for (size_t i = 0; i < main.triangles.size(); ++i) EXPECT_EQ(out.triangles[i], main.triangles[i]);

  // A blob of many triangles is kept when its area is above the fraction.
  c.min_component_triangles = 10;
  c.min_component_area_fraction = 1e-4;
  mesh::RefineReport keep;
  EXPECT_EQ(mesh::removeSmallComponents(both, c, &keep).triangles.size(), both.triangles.size());
  EXPECT_EQ(keep.components_kept, 2u);
}

TEST(Refine, TaubinReducesNoiseOnAPlane) {
  TriangleMesh plane = grid(41, 0.05f);
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  for (auto& p : plane.vertices.points) p.z() = noise(rng);
  const double before = rmsZ(plane);
  mesh::RefineConfig c;
  mesh::RefineReport report;
  const TriangleMesh out = mesh::smoothMesh(plane, c, &report);
  const double after = rmsZ(out);
  // White noise of 1 cm: the RMS of z drops by more than a factor 2 (2.5
  // measured; the border vertices are smoothed along the border only).
  EXPECT_NEAR(before, 0.01, 0.001);
  EXPECT_LT(after, before / 2.0) << before << " -> " << after;
  EXPECT_GT(report.mean_displacement, 0.003);
  EXPECT_LT(report.max_displacement, 0.06);
  EXPECT_EQ(out.triangles, plane.triangles);
}

TEST(Refine, BilateralReducesNoiseOnAPlane) {
  TriangleMesh plane = grid(41, 0.05f);
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  for (auto& p : plane.vertices.points) p.z() = noise(rng);
  const double before = rmsZ(plane);
  mesh::RefineConfig c;
  c.smoothing = mesh::SmoothingMethod::kBilateral;
  const TriangleMesh out = mesh::smoothMesh(plane, c);
  const double after = rmsZ(out);
  EXPECT_LT(after, before / 2.0) << before << " -> " << after;
}

TEST(Refine, SmoothedSphereKeepsItsRadius) {
  for (const auto method : {mesh::SmoothingMethod::kTaubin, mesh::SmoothingMethod::kBilateral}) {
    TriangleMesh sphere = icosphere(4);
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.0f, 0.01f);
    for (auto& p : sphere.vertices.points) p *= 1.0f + noise(rng);
    const auto radiusStats = [](const TriangleMesh& m) {
      double sum = 0.0, sq = 0.0;
      for (const auto& p : m.vertices.points) {
        const double r = p.cast<double>().norm();
        sum += r;
        sq += r * r;
      }
      const double n = m.vertices.size(), mean = sum / n;
      return std::make_pair(mean, std::sqrt(sq / n - mean * mean));
    };
    mesh::RefineConfig c;
    c.smoothing = method;
    const TriangleMesh out = mesh::smoothMesh(sphere, c);
    const auto before = radiusStats(sphere), after = radiusStats(out);
    EXPECT_NEAR(after.first, 1.0, 0.01) << mesh::toString(method);
    EXPECT_LT(after.second, before.second / 2.0) << mesh::toString(method);
  }
}

TEST(Refine, NormalsAreRecomputedOutwardsAndAttributesFollowTheirVertices) {
  TriangleMesh sphere = icosphere(3);
  const size_t n = sphere.vertices.size();
  sphere.vertices.normals.assign(n, Eigen::Vector3f::UnitX());
  sphere.vertices.intensity.resize(n);
  sphere.vertices.colors.resize(n);
  for (size_t i = 0; i < n; ++i) {
    sphere.vertices.intensity[i] = static_cast<float>(i);
    sphere.vertices.colors[i] = common::Rgb{static_cast<uint8_t>(i % 256), 7, 9};
  }
  mesh::RefineConfig c;
  const TriangleMesh out = mesh::refineMesh(sphere, c);
  ASSERT_EQ(out.vertices.size(), n);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_GT(out.vertices.normals[i].dot(out.vertices.points[i].normalized()), 0.99f);
    EXPECT_EQ(out.vertices.intensity[i], static_cast<float>(i));
    EXPECT_EQ(out.vertices.colors[i], sphere.vertices.colors[i]);
  }
}

TEST(Refine, ColourByHeightDistanceAndUniform) {
  TriangleMesh m;
  m.vertices.push_back({0.0f, 0.0f, 0.0f});
  m.vertices.push_back({1.0f, 0.0f, 0.5f});
  m.vertices.push_back({0.0f, 1.0f, 1.0f});
  m.triangles.emplace_back(0, 1, 2);
  const common::Rgb lo{68, 1, 84}, mid{33, 144, 141}, hi{253, 231, 37};  // viridis 0, .5, 1

  mesh::RefineConfig c = noSteps();
  c.color_mode = mesh::ColourMode::kHeight;
  mesh::RefineReport report;
  TriangleMesh h = m;
  mesh::colourMesh(&h, c, nullptr, &report);
  ASSERT_EQ(h.vertices.colors.size(), 3u);
  EXPECT_EQ(h.vertices.colors[0], lo);
  EXPECT_EQ(h.vertices.colors[1], mid);
  EXPECT_EQ(h.vertices.colors[2], hi);
  EXPECT_DOUBLE_EQ(report.color_min, 0.0);
  EXPECT_DOUBLE_EQ(report.color_max, 1.0);
  // A given range: z = 0.5 is the start of [0.5, 1.5], z = 1 its middle.
  c.color_min = 0.5;
  c.color_max = 1.5;
  mesh::colourMesh(&h, c);
  EXPECT_EQ(h.vertices.colors[0], lo);
  EXPECT_EQ(h.vertices.colors[1], lo);
  EXPECT_EQ(h.vertices.colors[2], mid);

  // Distance to the plane z = 0, as a mesh and as a cloud of its corners and centre.
  TriangleMesh ref;
  for (float x : {-5.0f, 5.0f}) {
    for (float y : {-5.0f, 5.0f}) ref.vertices.push_back({x, y, 0.0f});
  }
  ref.triangles = {{0, 1, 3}, {0, 3, 2}};
  TriangleMesh d = m;
  d.vertices.points = {{0.3f, 0.2f, 0.0f}, {-1.0f, 2.0f, -0.25f}, {4.0f, -4.0f, 0.5f}};
  c = noSteps();
  c.color_mode = mesh::ColourMode::kDistance;
  c.color_min = 0.0;
  c.color_max = 0.5;
  const mesh::DistanceReference plane = mesh::DistanceReference::fromMesh(ref);
  EXPECT_TRUE(plane.isMesh());
  mesh::colourMesh(&d, c, &plane);
  EXPECT_EQ(d.vertices.colors[0], lo);
  EXPECT_EQ(d.vertices.colors[1], mid);
  EXPECT_EQ(d.vertices.colors[2], hi);
  common::PointCloud cloud;
  cloud.push_back({0.3f, 0.2f, 0.0f});
  cloud.push_back({-1.0f, 2.0f, 0.0f});
  cloud.push_back({4.0f, -4.0f, 0.0f});
  const mesh::DistanceReference points = mesh::DistanceReference::fromCloud(cloud);
  EXPECT_FALSE(points.isMesh());
  const std::vector<double> dist = points.distances(d.vertices.points);
  EXPECT_NEAR(dist[0], 0.0, 1e-6);
  EXPECT_NEAR(dist[1], 0.25, 1e-6);
  EXPECT_NEAR(dist[2], 0.5, 1e-6);
  TriangleMesh d2 = d;
  d2.vertices.colors.clear();
  mesh::colourMesh(&d2, c, &points);
  EXPECT_EQ(d2.vertices.colors, d.vertices.colors);

  c = noSteps();
  c.color_mode = mesh::ColourMode::kUniform;
  c.uniform_color = common::Rgb{10, 20, 30};
  TriangleMesh u = m;
  mesh::colourMesh(&u, c);
  EXPECT_EQ(u.vertices.colors, std::vector<common::Rgb>(3, common::Rgb{10, 20, 30}));

  // Intensity through the grey map: 0 black, 50 mid-grey, 100 white.
  c = noSteps();
  c.color_mode = mesh::ColourMode::kIntensity;
  c.color_map = mesh::ColourMap::kGrey;
  TriangleMesh in = m;
  EXPECT_THROW(mesh::colourMesh(&in, c), std::invalid_argument);
  in.vertices.intensity = {0.0f, 50.0f, 100.0f};
  mesh::colourMesh(&in, c);
  EXPECT_EQ(in.vertices.colors[0], (common::Rgb{0, 0, 0}));
  EXPECT_EQ(in.vertices.colors[1], (common::Rgb{128, 128, 128}));
  EXPECT_EQ(in.vertices.colors[2], (common::Rgb{255, 255, 255}));

  c.color_mode = mesh::ColourMode::kDistance;
  EXPECT_THROW(mesh::colourMesh(&in, c), std::invalid_argument);
}

TEST(Refine, ColourMapsHaveTheirKnownEnds) {
  EXPECT_EQ(mesh::colourMap(mesh::ColourMap::kViridis, -1.0), (common::Rgb{68, 1, 84}));
  EXPECT_EQ(mesh::colourMap(mesh::ColourMap::kViridis, 2.0), (common::Rgb{253, 231, 37}));
  EXPECT_EQ(mesh::colourMap(mesh::ColourMap::kViridis, NAN), (common::Rgb{68, 1, 84}));
  // Turbo: dark blue-violet at 0, green in the middle, dark red at 1.
  const common::Rgb t0 = mesh::colourMap(mesh::ColourMap::kTurbo, 0.0);
  const common::Rgb t5 = mesh::colourMap(mesh::ColourMap::kTurbo, 0.5);
  const common::Rgb t1 = mesh::colourMap(mesh::ColourMap::kTurbo, 1.0);
  EXPECT_GT(t0.b, t0.g);
  EXPECT_LT(t0.r + t0.g + t0.b, 120);
  EXPECT_GT(t5.g, 200);
  EXPECT_GT(t1.r, 100);
  EXPECT_LT(t1.g, 40);
  EXPECT_EQ(mesh::parseColourMap("turbo"), mesh::ColourMap::kTurbo);
  EXPECT_THROW(mesh::parseColourMap("jet"), std::invalid_argument);
}

TEST(Refine, NonManifoldInputIsRepairedNotCrashedOn) {
  // Three triangles on the edge 0-1 (a book), a bowtie at vertex 5, a duplicate
  // of the first triangle, a degenerate one, a NaN vertex and an unused vertex.
  TriangleMesh m;
  for (const Eigen::Vector3f& p : std::vector<Eigen::Vector3f>{{0, 0, 0},
                                                               {1, 0, 0},
                                                               {0.5f, 1, 0},
                                                               {0.5f, -1, 0},
                                                               {0.5f, 0, 1},
                                                               {3, 0, 0},
                                                               {4, 1, 0},
                                                               {4, -1, 0},
                                                               {2, 1, 0},
                                                               {2, -1, 0},
                                                               {NAN, 0, 0},
                                                               {9, 9, 9}}) {
    m.vertices.push_back(p);
  }
  m.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}, {5, 6, 7},
                 {5, 8, 9}, {2, 1, 0}, {0, 0, 1}, {10, 5, 6}};
  mesh::RefineReport report;
  const TriangleMesh r = mesh::repairMesh(m, &report);
  EXPECT_EQ(report.invalid_triangles_removed, 2u);       // {0, 0, 1} and the NaN one
  EXPECT_EQ(report.duplicate_triangles_removed, 1u);     // {2, 1, 0}
  EXPECT_EQ(report.non_manifold_triangles_removed, 1u);  // {0, 1, 4}: 0 -> 1 is taken
  EXPECT_EQ(report.non_manifold_vertices_split, 1u);     // vertex 5: two fans
  EXPECT_EQ(r.triangles.size(), 4u);
  // Vertices 4, 10 and 11 are unused; 5 has a copy.
  EXPECT_EQ(r.vertices.size(), 12u - 3u + 1u);
  EXPECT_NO_THROW(r.validate());

  mesh::RefineConfig c;
  mesh::RefineReport full;
  TriangleMesh out;
  ASSERT_NO_THROW(out = mesh::refineMesh(m, c, &full));
  EXPECT_NO_THROW(out.validate());
  EXPECT_GT(full.nonManifoldRepairs(), 0u);
  EXPECT_FALSE(mesh::formatRefineReport(full).empty());
}

TEST(Refine, BadInputGivesClearErrors) {
  mesh::RefineConfig c;
  TriangleMesh empty;
  empty.vertices.push_back({0, 0, 0});
  EXPECT_THROW(mesh::refineMesh(empty, c), std::invalid_argument);
  TriangleMesh bad = grid(3, 1.0f);
  bad.triangles.emplace_back(0, 1, 99);
  EXPECT_THROW(mesh::refineMesh(bad, c), common::FormatError);

  TriangleMesh degenerate = grid(3, 1.0f);
  for (auto& t : degenerate.triangles) t[1] = t[0];
  try {
    mesh::refineMesh(degenerate, c);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no valid triangles"), std::string::npos) << e.what();
  }

  const TriangleMesh ok = grid(3, 1.0f);
  mesh::RefineConfig shrink;
  shrink.taubin_mu = -0.3;
  try {
    mesh::refineMesh(ok, shrink);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("taubin_mu"), std::string::npos) << e.what();
  }
  mesh::RefineConfig nan;
  nan.max_hole_perimeter = NAN;
  EXPECT_THROW(mesh::refineMesh(ok, nan), std::invalid_argument);
  mesh::RefineConfig distance;
  distance.color_mode = mesh::ColourMode::kDistance;
  EXPECT_THROW(mesh::refineMesh(ok, distance), std::invalid_argument);
  distance.color_reference = "/nonexistent/reference.ply";
  try {
    mesh::refineMesh(ok, distance);
    FAIL() << "expected IoError";
  } catch (const common::Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/reference.ply"), std::string::npos);
  }
  EXPECT_THROW(mesh::parseSmoothingMethod("laplace"), std::invalid_argument);
  EXPECT_THROW(mesh::parseColourMode("rainbow"), std::invalid_argument);
  EXPECT_EQ(mesh::parseSmoothingMethod("bilateral"), mesh::SmoothingMethod::kBilateral);
  EXPECT_EQ(mesh::parseColourMode("height"), mesh::ColourMode::kHeight);
}

TEST(Refine, FullRefinementReportsEveryStep) {
  // A holed sphere with a detached blob, noisy.
  TriangleMesh m = sphereWithHole();
  std::mt19937 rng(6);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  for (auto& p : m.vertices.points) p *= 1.0f + noise(rng);
  const TriangleMesh blob = icosphere(1, 0.05, Eigen::Vector3f(3.0f, 0.0f, 0.0f));
  const int offset = static_cast<int>(m.vertices.size());
  for (const auto& p : blob.vertices.points) m.vertices.push_back(p);
  for (const auto& t : blob.triangles) m.triangles.push_back(t + Eigen::Vector3i::Constant(offset));

  mesh::RefineConfig c;
  c.max_hole_perimeter = 4.0;
  c.color_mode = mesh::ColourMode::kHeight;
  mesh::RefineReport r;
  const TriangleMesh out = mesh::refineMesh(m, c, &r);
  EXPECT_EQ(r.components_removed, 1u);
  EXPECT_EQ(r.holes_filled, 1u);
  EXPECT_EQ(r.holesLeftOpen(), 0u);
  EXPECT_GT(r.mean_displacement, 0.0);
  EXPECT_TRUE(closedAndOriented(out));
  EXPECT_EQ(out.vertices.colors.size(), out.vertices.size());
  EXPECT_EQ(r.output_triangles, out.triangles.size());
  const std::string text = mesh::formatRefineReport(r);
  EXPECT_NE(text.find("components: 1 removed"), std::string::npos) << text;
  EXPECT_NE(text.find("holes: 1 filled"), std::string::npos) << text;
  EXPECT_NE(text.find("smoothing: taubin"), std::string::npos) << text;
  EXPECT_NE(text.find("colour: height"), std::string::npos) << text;
}

TEST(Refine, DistanceReferenceLoadsMeshesAndClouds) {
  test::TempDir dir;
  TriangleMesh plane = grid(3, 1.0f);
  common::writePly(dir.file("mesh.ply"), plane);
  common::writePly(dir.file("cloud.ply"), plane.vertices);
  const mesh::DistanceReference m = mesh::DistanceReference::load(dir.file("mesh.ply"));
  const mesh::DistanceReference c = mesh::DistanceReference::load(dir.file("cloud.ply"));
  EXPECT_TRUE(m.isMesh());
  EXPECT_FALSE(c.isMesh());
  // Above the middle of a cell: 0.3 m from the plane, sqrt(0.5^2 * 2 + 0.3^2) from a corner.
  const std::vector<Eigen::Vector3f> q = {{0.5f, 0.5f, 0.3f}};
  EXPECT_NEAR(m.distances(q)[0], 0.3, 1e-6);
  EXPECT_NEAR(c.distances(q)[0], std::sqrt(0.59), 1e-6);
  test::writeText(dir.file("ref.xyz"), "0 0 0\n");
  EXPECT_THROW(mesh::DistanceReference::load(dir.file("ref.xyz")), common::FormatError);
  EXPECT_THROW(mesh::DistanceReference::load(dir.file("none.ply")), common::IoError);
}
