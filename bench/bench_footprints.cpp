// Inspection coverage (frames::CoverageMap) of 1000 images of the simulated
// MAV's camera, along its mission, against the simulated hull meshed to about
// 1 M triangles, on two threads (issue 17: under 10 s, the BVH and the grid
// included). Also the footprints of those images against the same mesh.

#include <cmath>
#include <cstdio>
#include <ctime>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/frames/coverage.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/mesh/ray_query.h"
#include "hull_modelling/sim/motion.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling;

int main() {
  sim::SurveyConfig survey;
  // The hull's default mesh scaled up to about a million triangles.
  const size_t base = sim::makeHullWorld(survey.hull).structure.triangleCount();
  const double scale = std::sqrt(1.0e6 / static_cast<double>(base));
  sim::HullWorldConfig fine = survey.hull;
  fine.stations = static_cast<int>(std::lround(fine.stations * scale));
  fine.levels = static_cast<int>(std::lround(fine.levels * scale));
  // The ends and the deck do not grow with the square of the scale: once more.
  const size_t first = sim::makeHullWorld(fine).structure.triangleCount();
  const double again = std::sqrt(1.0e6 / static_cast<double>(first));
  fine.stations = static_cast<int>(std::ceil(fine.stations * again));
  fine.levels = static_cast<int>(std::ceil(fine.levels * again));
  const sim::World world = sim::makeHullWorld(fine);
  const common::TriangleMesh& hull = world.structure.mesh;
  bench::info("coverage_mesh_triangles", static_cast<double>(hull.triangles.size()), "triangles");

  const frames::CameraModel camera = survey.mav_camera.model();

  frames::CoverageConfig config;
  config.threads = 2;
  const common::Stopwatch build_watch;
  const frames::CoverageMap map(hull, config);
  const double build = build_watch.seconds();

  // 1000 images along the mission whose centre ray meets the hull (as the
  // footprints keep them), from candidates spread evenly over its time.
  const sim::WaypointTrajectory mission =
      sim::mavMission(world, fine, survey.tank, survey.mission, survey.start_time);
  const Eigen::Isometry3d hull_T_earth = world.earth_T_hull.inverse();
  std::vector<frames::FootprintImage> candidates;
  const int tries = 8000;
  for (int i = 0; i < tries; ++i) {
    const double t =
        mission.startTime() + (mission.endTime() - mission.startTime()) * (i + 0.5) / tries;
    frames::FootprintImage image;
    image.stamp = t;
    image.hull_T_camera = hull_T_earth * mission.state(t).pose * survey.mav_T_camera;
    image.camera = camera;
    const Eigen::Vector3d axis = image.hull_T_camera.linear().col(2);
    if (map.rayQuery().intersect(image.hull_T_camera.translation(), axis, 0.0, 30.0).found()) {
      candidates.push_back(image);
    }
  }
  if (candidates.size() < 1000) {
    std::printf("only %zu of %d mission poses look at the hull\n", candidates.size(), tries);
    return 1;
  }
  std::vector<frames::CoverageView> views;
  frames::FootprintConfig fconfig;
  fconfig.select_every = 1;
  frames::FootprintPipeline footprints(fconfig);
  footprints.setMesh(&map.rayQuery());
  const common::Stopwatch footprint_watch;
  for (size_t k = 0; k < 1000; ++k) {
    const frames::FootprintImage& image = candidates[k * candidates.size() / 1000];
    views.push_back({image.hull_T_camera, image.camera});
    footprints.addImage(image);
  }
  const double footprint_seconds = footprint_watch.seconds();

  // Process CPU time too: on a machine that others share, the wall time of
  // two threads is not the work they did.
  const std::clock_t cpu_start = std::clock();
  const frames::CoverageResult r = map.compute(views);
  const double cpu = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  const double seconds = build + r.seconds;
  std::printf(
      "%zu triangles, %zu images: BVH and grid %.2f s, coverage %.2f s (%zu occlusion rays, "
      "%.1f M/s); covered %.1f %% of %.0f m^2, %.1f %% at %.0f mm/px; %zu footprints in %.1f ms\n",
      hull.triangles.size(), r.views, build, r.seconds, r.occlusion_rays,
      1e-6 * r.occlusion_rays / r.seconds, 100 * r.coveredShare(), r.total_area,
      100 * r.resolvedShare(), config.required_resolution, footprints.counters().footprints,
      1e3 * footprint_seconds);
  bench::info("coverage_build_s", build, "s");
  bench::info("coverage_compute_s", r.seconds, "s");
  bench::info("coverage_compute_cpu_s", cpu, "s");
  bench::info("coverage_covered_share", r.coveredShare(), "");
  const bool met = bench::report("coverage_1000_images_1M_triangles_s", seconds, "s", 10.0, false);
  bench::info("footprints_1000_images_ms", 1e3 * footprint_seconds, "ms");
  return met && r.views == 1000 ? 0 : 1;
}
