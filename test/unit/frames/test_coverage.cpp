// Coverage of a hand-built case: a 10 m x 10 m plane seen from 10 m above by
// one camera, with a box between them that hides a known part of it.

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/frames/coverage.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/mesh/ray_query.h"
#include "hull_modelling/sim/basic_worlds.h"
#include "hull_modelling/sim/motion.h"
#include "hull_modelling/sim/survey.h"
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
    const double v = test::jsonNumber(json, key);
    EXPECT_FALSE(std::isnan(v)) << key;
    return v;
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

TEST(Coverage, AgreesWithABruteForceCountOnTheSimulatedHull) {
  // The MAV's views along its mission against the simulated hull, checked
  // triangle by triangle against every sample tested directly (no grid, no
  // frustum culling) with one intersection ray per triangle.
  const sim::SurveyConfig survey;
  const sim::World world = sim::makeWorld(survey);
  const common::TriangleMesh& hull = world.structure.mesh;
  const frames::CameraModel camera = survey.mav_camera.model();
  const sim::WaypointTrajectory mission =
      sim::mavMission(world, survey.hull, survey.tank, survey.mission, survey.start_time);
  const Eigen::Isometry3d hull_T_earth = world.earth_T_hull.inverse();
  std::vector<frames::CoverageView> views;
  for (int i = 0; i < 40; ++i) {
    const double t = mission.startTime() + (mission.endTime() - mission.startTime()) * i / 40.0;
    views.push_back({hull_T_earth * mission.state(t).pose * survey.mav_T_camera, camera});
  }
  frames::CoverageConfig config;
  config.threads = 2;
  const frames::CoverageMap map(hull, config);
  const frames::CoverageResult r = map.compute(views);

  const size_t n = hull.triangles.size();
  std::vector<uint32_t> count(n, 0);
  std::vector<float> best(n, std::numeric_limits<float>::infinity());
  const double cos_max = std::cos(config.max_incidence);
  for (const frames::CoverageView& v : views) {
    const Eigen::Vector3d o = v.hull_T_camera.translation();
    const Eigen::Matrix3d rt = v.hull_T_camera.linear().transpose();
    for (size_t i = 0; i < n; ++i) {
      const auto& t = hull.triangles[i];
      const Eigen::Vector3d a = hull.vertices.points[t[0]].cast<double>(),
                            b = hull.vertices.points[t[1]].cast<double>(),
                            c = hull.vertices.points[t[2]].cast<double>();
      const Eigen::Vector3d normal = (b - a).cross(c - a).normalized();
      const Eigen::Vector3d samples[4] = {(4 * a + b + c) / 6, (a + 4 * b + c) / 6,
                                          (a + b + 4 * c) / 6, (a + b + c) / 3};
      bool any = false;
      float res = std::numeric_limits<float>::infinity();
      for (const Eigen::Vector3d& p : samples) {
        const Eigen::Vector3d d = p - o;
        const double dist = d.norm(), cos_inc = -normal.dot(d) / dist;
        if (dist > config.max_distance || cos_inc < cos_max) continue;
        const Eigen::Vector3d q = rt * d;
        if (q.z() <= 0) continue;
        const double u = camera.fx * q.x() / q.z() + camera.cx;
        const double w = camera.fy * q.y() / q.z() + camera.cy;
        if (u < -0.5 || u > camera.width - 0.5 || w < -0.5 || w > camera.height - 0.5) continue;
        any = true;
        res = std::min(res, static_cast<float>(1000 * dist / (camera.fx * cos_inc)));
      }
      if (!any) continue;
      const Eigen::Vector3d d = samples[3] - o;
      const double margin = 0.005 + 2.5e-4 * config.max_distance;
      if (map.rayQuery().intersect(o, d.normalized(), 0.0, d.norm() - margin).found()) continue;
      ++count[i];
      best[i] = std::min(best[i], res);
    }
  }
  size_t seen = 0, count_differs = 0, resolution_differs = 0;
  for (size_t i = 0; i < n; ++i) {
    seen += count[i] > 0;
    count_differs += count[i] != r.count[i];
    if (count[i] > 0 && r.count[i] > 0 && std::abs(best[i] - r.best_resolution[i]) > 1e-3 * best[i])
      ++resolution_differs;
  }
  EXPECT_GT(seen, n / 20) << "the views should see a good part of the hull";
  // Float rounding at the limits may flip a triangle or two; no more.
  EXPECT_LE(count_differs, n / 2000 + 2) << "of " << seen << " seen";
  EXPECT_LE(resolution_differs, n / 2000 + 2);
  EXPECT_EQ(r.views, views.size());
  RecordProperty("triangles", static_cast<int>(n));
  RecordProperty("seen", static_cast<int>(seen));
  RecordProperty("count_differs", static_cast<int>(count_differs));
}

TEST(Coverage, ADistortedImageCoversItsUndistortedOutline) {
  // A 30 m x 30 m plane of 0.15 m quads, 10 m below a camera with barrel
  // distortion: the covered area is the image border's outline, undistorted,
  // on the plane (larger than the pinhole's 12.8 m x 9.6 m).
  sim::WorldPart part;
  const int cells = 200;
  const float step = 30.0f / cells;
  for (int i = 0; i < cells; ++i) {
    for (int j = 0; j < cells; ++j) {
      const float x = -15 + i * step, y = -15 + j * step;
      sim::addQuad(part, {x, y, 0}, {x + step, y, 0}, {x + step, y + step, 0}, {x, y + step, 0},
                   sim::Material::kHull);
    }
  }
  frames::CoverageView view = downView();
  view.camera.width = 640;
  view.camera.height = 480;
  view.camera.fx = view.camera.fy = 500;
  view.camera.cx = 319.5;
  view.camera.cy = 239.5;
  frames::CoverageConfig config;
  config.max_incidence = 1.5;
  const double pinhole = 12.8 * 9.6;
  EXPECT_NEAR(frames::CoverageMap(part.mesh, config).compute({view}).covered_area, pinhole,
              0.01 * pinhole);
  view.camera.model = frames::DistortionModel::kPlumbBob;
  view.camera.d = {-0.25, 0.05, 0, 0, 0};
  std::vector<Eigen::Vector2d> border;
  const int per_edge = 200;
  for (int i = 0; i < per_edge; ++i) border.emplace_back(-0.5 + 640.0 * i / per_edge, -0.5);
  for (int i = 0; i < per_edge; ++i) border.emplace_back(639.5, -0.5 + 480.0 * i / per_edge);
  for (int i = 0; i < per_edge; ++i) border.emplace_back(639.5 - 640.0 * i / per_edge, 479.5);
  for (int i = 0; i < per_edge; ++i) border.emplace_back(-0.5, 479.5 - 480.0 * i / per_edge);
  const std::vector<Eigen::Vector2d> outline = view.camera.undistort(border);
  double area = 0;  // shoelace, pixels -> metres at 10 m with f = 500
  for (size_t i = 0; i < outline.size(); ++i) {
    const Eigen::Vector2d& a = outline[i];
    const Eigen::Vector2d& b = outline[(i + 1) % outline.size()];
    area += 0.5 * (a.x() * b.y() - b.x() * a.y());
  }
  area = std::abs(area) * (10.0 / 500.0) * (10.0 / 500.0);
  ASSERT_GT(area, 1.1 * pinhole);
  ASSERT_LT(area, 30.0 * 30.0);
  const frames::CoverageResult r = frames::CoverageMap(part.mesh, config).compute({view});
  EXPECT_NEAR(r.covered_area, area, 0.01 * area);
  // The footprint's corners are the outline's corners.
  const std::array<Eigen::Vector3d, 5> rays = frames::centreAndCornerRays(view.camera);
  EXPECT_NEAR(rays[1].x() / rays[1].z() * 500 + 319.5, outline[0].x(), 1e-6);
  EXPECT_NEAR(rays[1].y() / rays[1].z() * 500 + 239.5, outline[0].y(), 1e-6);
}
