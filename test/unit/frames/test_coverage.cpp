// Coverage of a hand-built case: a 10 m x 10 m plane seen from 10 m above by
// one camera, with a box between them that hides a known part of it.

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/frames/coverage.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/sim/basic_worlds.h"
#include "test_support.h"

using namespace hull_modelling;

namespace {

constexpr int kCells = 100;  // per side of the plane: 0.1 m quads, 20000 triangles
constexpr size_t kPlaneTriangles = 2 * kCells * kCells;

// The plane z = 0, x and y in [-5, 5], normal +z; then a closed box
// x in [0.37, 6], y in [-6, 6], z in [4, 5] with outward normals.
common::TriangleMesh planeAndBox() {
  sim::WorldPart part;
  const float step = 10.0f / kCells;
  for (int i = 0; i < kCells; ++i) {
    for (int j = 0; j < kCells; ++j) {
      const float x = -5 + i * step, y = -5 + j * step;
      sim::addQuad(part, {x, y, 0}, {x + step, y, 0}, {x + step, y + step, 0}, {x, y + step, 0},
                   sim::Material::kHull);
    }
  }
  const float x0 = 0.37f, x1 = 6, y0 = -6, y1 = 6, z0 = 4, z1 = 5;
  const auto m = sim::Material::kHull;
  sim::addQuad(part, {x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}, m);  // top, +z
  sim::addQuad(part, {x0, y0, z0}, {x0, y1, z0}, {x1, y1, z0}, {x1, y0, z0}, m);  // bottom, -z
  sim::addQuad(part, {x0, y0, z0}, {x0, y0, z1}, {x0, y1, z1}, {x0, y1, z0}, m);  // -x
  sim::addQuad(part, {x1, y0, z0}, {x1, y1, z0}, {x1, y1, z1}, {x1, y0, z1}, m);  // +x
  sim::addQuad(part, {x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1}, m);  // -y
  sim::addQuad(part, {x0, y1, z0}, {x0, y1, z1}, {x1, y1, z1}, {x1, y1, z0}, m);  // +y
  return part.mesh;
}

frames::CameraModel squareCamera() {
  frames::CameraModel c;
  c.width = c.height = 800;
  c.fx = c.fy = 600;
  c.cx = c.cy = 399.5;
  return c;
}

// Looking straight down from (0, 0, 10): image x along +x, image y along -y.
frames::CoverageView downView(double height = 10.0) {
  frames::CoverageView v;
  v.hull_T_camera.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  v.hull_T_camera.translation() = Eigen::Vector3d(0, 0, height);
  v.camera = squareCamera();
  return v;
}

// The ray from the camera to (X, Y, 0) passes z = 4 at x = 0.6 X: the box
// (from x = 0.37) hides the plane from X = 0.37 / 0.6 on.
constexpr double kShadowStart = 0.37 / 0.6;
constexpr double kVisibleArea = 100.0 - (5.0 - kShadowStart) * 10.0;  // 56.1667 m^2

double planeArea(const common::TriangleMesh& mesh, const std::vector<float>& fraction) {
  double area = 0;
  for (size_t i = 0; i < kPlaneTriangles; ++i) {
    const auto& t = mesh.triangles[i];
    const Eigen::Vector3f a = mesh.vertices.points[t[0]], b = mesh.vertices.points[t[1]],
                          c = mesh.vertices.points[t[2]];
    area += 0.5 * (b - a).cross(c - a).norm() * fraction[i];
  }
  return area;
}

// The triangle of the plane whose first quad corner is (x, y) (lower of the two).
size_t planeTriangle(double x, double y) {
  const int i = static_cast<int>(std::floor((x + 5) / 0.1));
  const int j = static_cast<int>(std::floor((y + 5) / 0.1));
  return 2 * (static_cast<size_t>(i) * kCells + j);
}

}  // namespace

TEST(Coverage, PlaneHalfHiddenByABoxMatchesTheHandComputedArea) {
  const common::TriangleMesh mesh = planeAndBox();
  for (int samples : {1, 4}) {
    frames::CoverageConfig config;
    config.samples = samples;
    config.threads = 2;
    const frames::CoverageMap map(mesh, config);
    const frames::CoverageResult r = map.compute({downView()});
    EXPECT_EQ(r.views, 1u);
    EXPECT_EQ(r.skipped_views, 0u);
    const double seen = planeArea(mesh, r.seen_fraction);
    EXPECT_NEAR(seen, kVisibleArea, 0.01 * kVisibleArea) << samples << " samples";
    // Seen and hidden triangles on either side of the shadow's edge.
    EXPECT_EQ(r.count[planeTriangle(-2.0, -2.0)], 1u);
    EXPECT_EQ(r.count[planeTriangle(0.45, 3.0)], 1u);
    EXPECT_EQ(r.count[planeTriangle(0.8, 3.0)], 0u);
    EXPECT_EQ(r.count[planeTriangle(4.5, -4.5)], 0u);
    // Resolution under the camera: 10 m / 600 px = 16.7 mm per pixel.
    EXPECT_NEAR(r.best_resolution[planeTriangle(-0.1, -0.1)], 1000.0 * 10.0 / 600.0, 0.2);
    // A corner of the plane: 12.25 m away at 35.3 deg, 1000 * 12.25 / (600 cos).
    const double d = std::sqrt(150.0), cos_inc = 10.0 / d;
    EXPECT_NEAR(r.best_resolution[planeTriangle(-4.95, -4.95)], 1000.0 * d / (600.0 * cos_inc),
                0.5);
    // Everything the plane shows is coarser than 10 mm/px: nothing resolved on it.
    EXPECT_EQ(planeArea(mesh, r.resolved_fraction), 0.0);
    // The box's top is seen too: the whole mesh's covered area is larger.
    EXPECT_GT(r.covered_area, seen + 1.0);
    EXPECT_GT(r.coveredShare(), 0.0);
    EXPECT_LT(r.coveredShare(), 1.0);
  }
}

TEST(Coverage, RequiredResolutionDistanceIncidenceAndSideAreApplied) {
  const common::TriangleMesh mesh = planeAndBox();
  frames::CoverageConfig config;
  config.required_resolution = 20.0;  // mm/px: met within 12 m straight below
  const frames::CoverageMap map(mesh, config);
  const frames::CoverageResult r = map.compute({downView()});
  // resolution = 1000 d / (600 cos) = 1000 (100 + rho^2) / 6000 <= 20: rho <= sqrt(20).
  const double resolved = planeArea(mesh, r.resolved_fraction);
  // The disc of radius R = sqrt(20) where x < a: R^2 acos(-a / R) + a sqrt(R^2 - a^2).
  const double disc_left_of_shadow = 20.0 * std::acos(-kShadowStart / std::sqrt(20.0)) +
                                     kShadowStart * std::sqrt(20.0 - kShadowStart * kShadowStart);
  EXPECT_NEAR(resolved, disc_left_of_shadow, 0.02 * disc_left_of_shadow);

  // 11 m range: only the disc of radius sqrt(21) under the camera counts.
  config.max_distance = 11.0;
  const frames::CoverageResult near = frames::CoverageMap(mesh, config).compute({downView()});
  const double near_area = 21.0 * std::acos(-kShadowStart / std::sqrt(21.0)) +
                           kShadowStart * std::sqrt(21.0 - kShadowStart * kShadowStart);
  EXPECT_NEAR(planeArea(mesh, near.seen_fraction), near_area, 0.02 * near_area);

  // 30 deg incidence: rho <= 10 tan 30 = 5.77 m, the disc clipped by the plane.
  config.max_distance = 20.0;
  config.max_incidence = 30.0 * M_PI / 180.0;
  const frames::CoverageResult steep = frames::CoverageMap(mesh, config).compute({downView()});
  EXPECT_LT(planeArea(mesh, steep.seen_fraction), kVisibleArea - 1.0);
  EXPECT_EQ(steep.count[planeTriangle(-4.95, -4.95)], 0u);  // 35 deg
  EXPECT_EQ(steep.count[planeTriangle(-3.0, -3.0)], 1u);    // 23 deg

  // From below, the plane faces away: nothing of it is seen, unless two-sided.
  frames::CoverageView below = downView();
  below.hull_T_camera.linear() << 1, 0, 0, 0, 1, 0, 0, 0, 1;  // looking up
  below.hull_T_camera.translation() = Eigen::Vector3d(0, 0, -10);
  config = frames::CoverageConfig();
  EXPECT_EQ(planeArea(mesh, frames::CoverageMap(mesh, config).compute({below}).seen_fraction), 0.0);
  config.two_sided = true;
  EXPECT_NEAR(planeArea(mesh, frames::CoverageMap(mesh, config).compute({below}).seen_fraction),
              100.0, 1.0);
}

TEST(Coverage, ViewsAreCountedAndBadViewsSkipped) {
  const common::TriangleMesh mesh = planeAndBox();
  frames::CoverageConfig config;
  config.threads = 2;
  const frames::CoverageMap map(mesh, config);
  frames::CoverageView bad = downView();
  bad.hull_T_camera.translation().x() = std::numeric_limits<double>::quiet_NaN();
  frames::CoverageView no_camera = downView();
  no_camera.camera.fx = 0;
  frames::CoverageView shifted = downView();
  shifted.hull_T_camera.translation().x() = -3.0;  // sees x < 2 only, the shadow moves too
  const frames::CoverageResult r = map.compute({downView(), bad, downView(), no_camera, shifted});
  EXPECT_EQ(r.views, 3u);
  EXPECT_EQ(r.skipped_views, 2u);
  EXPECT_EQ(r.count[planeTriangle(-2.0, -2.0)], 3u);
  EXPECT_EQ(r.count[planeTriangle(4.5, -4.5)], 0u);
  // From x = -3 the box hides the plane from x = -3 + (0.37 + 3) / 0.6 on only.
  const double shifted_start = -3.0 + 3.37 / 0.6;
  const double seen = planeArea(mesh, r.seen_fraction);
  EXPECT_NEAR(seen, 100.0 - (5.0 - shifted_start) * 10.0, 1.0);
  EXPECT_EQ(r.count[planeTriangle(1.5, 0.0)], 1u);  // in the first view's shadow only
}

TEST(Coverage, BadInputIsRefused) {
  common::TriangleMesh empty;
  EXPECT_THROW(frames::CoverageMap(empty, frames::CoverageConfig()), std::invalid_argument);
  common::TriangleMesh broken = planeAndBox();
  broken.triangles.emplace_back(0, 1, 1 << 30);
  EXPECT_THROW(frames::CoverageMap(broken, frames::CoverageConfig()), common::FormatError);
  frames::CoverageConfig config;
  config.samples = 3;
  EXPECT_THROW(frames::CoverageMap(planeAndBox(), config), std::invalid_argument);
  config = frames::CoverageConfig();
  config.max_incidence = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(frames::CoverageMap(planeAndBox(), config), std::invalid_argument);
  // No views: nothing covered, no crash.
  const frames::CoverageResult r = frames::CoverageMap(planeAndBox(), {}).compute({});
  EXPECT_EQ(r.covered_area, 0.0);
  EXPECT_EQ(r.trianglesSeen(), 0u);
  EXPECT_NEAR(r.total_area, 100.0 + 2 * 5.63 * 12 + 2 * 12 * 1 + 2 * 5.63 * 1, 1e-3);
}

TEST(Coverage, PlyAndJsonWritersHoldTheResult) {
  const common::TriangleMesh mesh = planeAndBox();
  const frames::CoverageConfig config;
  const frames::CoverageMap map(mesh, config);
  const frames::CoverageResult r = map.compute({downView(), downView()});
  test::TempDir dir;
  frames::writeCoveragePly(dir.file("coverage.ply"), mesh, r);
  const common::TriangleMesh back = common::readPly(dir.file("coverage.ply"));
  ASSERT_EQ(back.triangles.size(), mesh.triangles.size());
  ASSERT_EQ(back.vertices.size(), 3 * mesh.triangles.size());
  ASSERT_EQ(back.vertices.colors.size(), back.vertices.size());
  const common::ScalarField* count = back.vertices.scalar("coverage_count");
  const common::ScalarField* res = back.vertices.scalar("resolution_mm_per_px");
  ASSERT_NE(count, nullptr);
  ASSERT_NE(res, nullptr);
  size_t grey = 0;
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const size_t v = back.triangles[i][k];
      EXPECT_EQ(back.vertices.points[v], mesh.vertices.points[mesh.triangles[i][k]]);
      EXPECT_EQ(count->values[v], static_cast<float>(r.count[i]));
      if (r.count[i] == 0) {
        EXPECT_TRUE(std::isnan(res->values[v]));
        EXPECT_EQ(back.vertices.colors[v], (common::Rgb{150, 150, 150}));
        grey += k == 0;
      } else {
        EXPECT_FLOAT_EQ(res->values[v], r.best_resolution[i]);
        EXPECT_FALSE(back.vertices.colors[v] == (common::Rgb{150, 150, 150}));
      }
    }
  }
  EXPECT_EQ(grey, mesh.triangles.size() - r.trianglesSeen());
  EXPECT_GT(grey, 0u);

  frames::writeCoverageJson(dir.file("coverage.json"), r, config);
  const std::string json = test::readText(dir.file("coverage.json"));
  auto number = [&](const std::string& key) {
    const size_t at = json.find("\"" + key + "\": ");
    EXPECT_NE(at, std::string::npos) << key;
    return at == std::string::npos ? NAN : std::strtod(json.c_str() + at + key.size() + 4, nullptr);
  };
  EXPECT_NEAR(number("covered_share"), r.coveredShare(), 1e-8);
  EXPECT_NEAR(number("covered_area"), r.covered_area, 1e-6);
  EXPECT_NEAR(number("resolved_share"), r.resolvedShare(), 1e-8);
  EXPECT_NEAR(number("total_area"), r.total_area, 1e-6);
  EXPECT_EQ(number("triangles"), static_cast<double>(mesh.triangles.size()));
  EXPECT_EQ(number("triangles_seen"), static_cast<double>(r.trianglesSeen()));
  EXPECT_EQ(number("views"), 2.0);
  EXPECT_EQ(number("required_resolution_mm_per_px"), config.required_resolution);
  EXPECT_NEAR(number("max_incidence"), config.max_incidence, 1e-9);
}
