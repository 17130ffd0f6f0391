// Speed, accuracy and completeness of the TSDF integration with true poses, on
// simulated 60 s MAV surveys: the hull at the default standoff (8 m from its
// side), the hull from 16 m, and the storage tank (its far wall 30 m and more
// away). Every 64x1024 sweep is deskewed with the ground-truth poses and
// integrated (exact ray casting, 2 threads, 50 m range, no carving;
// IntegratorConfig::forLidar() and MesherConfig::forLidar(), as
// offline_model and tsdf_mapper use them), at 0.15 and 0.10 m voxels.
//   targets: median time per sweep (deskew included) < 20 ms at 0.15 m voxels and
//            < 30 ms at 0.10 m on 2 cores (default hull survey); at 0.10 m the mesh
//            vertices near the structure lie within 0.008 m of it on average and
//            95 % within 0.020 m; at both sizes the mesh lies within a voxel of at
//            least 99 % of the structure surface the LiDAR saw (sampled uniformly
//            on the true surface every 5 cm, seen where a return fell within
//            5 cm) in every band of distance from the sensor up to 30 m, and 94 %
//            from 30 to 50 m. Parts thinner than 12 cm (railings, posts, stair
//            treads), which a voxel grid cannot represent, are reported apart.
// Usage: bench_tsdf [SECONDS [CASE]]  (simulated survey length, default 60; one
// case only: hull, hull_16m or tank)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/mesh/completeness.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"
#include "mesh_accuracy.h"
#include "survey_recorder.h"

using namespace hull_modelling;

namespace {

// Mapping with given poses as offline_model does it (forLidar): distances to the
// tangent plane of each return (normals from the sweep's grid) over its
// footprint, a band of one voxel behind the surface, and no cube across a jump of
// more than two voxels.
tsdf::IntegratorConfig integratorConfig() { return tsdf::IntegratorConfig::forLidar(); }

tsdf::MesherConfig mesherConfig() { return tsdf::MesherConfig::forLidar(); }

// Peak resident memory of this process, MB (VmHWM).
double peakResidentMb() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    if (key == "VmHWM:") {
      double kb = 0.0;
      status >> kb;
      return kb / 1024.0;
    }
    status.ignore(1 << 16, '\n');
  }
  return 0.0;
}

// Accuracy (distance of each mesh vertex within 0.5 m of the true structure to
// its surface; the quays and the ground are not part of the ground truth), with
// a breakdown by material, and completeness by distance band.
bool evaluateMesh(tsdf::TsdfLayer& layer, const sim::World& world,
                  const std::vector<mesh::SurfaceSample>& seen, const std::string& p,
                  bool accuracy_targets) {
  tsdf::MeshIntegrator mesher(&layer, mesherConfig());
  mesher.update(false);
  const common::TriangleMesh mesh = mesher.combinedMesh();
  bench::info(p + "mesh_triangles", static_cast<double>(mesh.triangles.size()), "triangles");
  const mesh::ClosestPointQuery truth(world.structure.mesh);
  const mesh::ClosestPointQuery surroundings(bench::surroundingsInHull(world));
  // Parts thinner than about a voxel (railings, posts, stair treads) cannot be
  // represented by a 0.10 m TSDF; shown apart.
  const std::vector<bool> thin_triangle = bench::thinTriangles(world.structure.mesh, 0.12f);
  std::vector<double> distances, thin, thick;
  std::map<sim::Material, std::vector<double>> by_material;
  for (const bench::VertexError& e :
       bench::vertexErrors(mesh, truth, Eigen::Isometry3d::Identity(), &surroundings)) {
    distances.push_back(e.distance);
    by_material[world.structure.materials[e.triangle]].push_back(e.distance);
    (thin_triangle[e.triangle] ? thin : thick).push_back(e.distance);
  }
  const bench::DistanceSummary all = bench::summarize(distances);
  bench::info(p + "mesh_vertices_on_structure", static_cast<double>(all.count), "vertices");
  bool met = true;
  if (accuracy_targets) {
    met = bench::report(p + "mesh_mean_distance", all.mean, "m", 0.008, false) && met;
    met = bench::report(p + "mesh_p95_distance", all.p95, "m", 0.020, false) && met;
  } else {
    bench::info(p + "mesh_mean_distance", all.mean, "m");
    bench::info(p + "mesh_p95_distance", all.p95, "m");
  }
  // Beside them, the parts a voxel grid can represent (thicker than 12 cm), then
  // the thin ones.
  for (const auto& [name, d] :
       {std::pair<const char*, const std::vector<double>&>{"other_parts", thick},
        {"thin_parts", thin}}) {
    const bench::DistanceSummary s = bench::summarize(d);
    bench::info(p + name + ".vertices", static_cast<double>(s.count), "vertices");
    bench::info(p + name + ".mean_distance", s.mean, "m");
    bench::info(p + name + ".p95_distance", s.p95, "m");
  }
  for (const auto& [material, d] : by_material) {
    const std::string m = p + "material_" + sim::materialName(material) + ".";
    const bench::DistanceSummary s = bench::summarize(d);
    bench::info(m + "vertices", static_cast<double>(s.count), "vertices");
    bench::info(m + "mean_distance", s.mean, "m");
    bench::info(m + "p95_distance", s.p95, "m");
  }
  // Completeness of what a voxel grid can represent (targets), and of the thin parts.
  std::vector<mesh::SurfaceSample> thin_seen, other_seen;
  for (const mesh::SurfaceSample& x : seen) {
    (thin_triangle[x.triangle] ? thin_seen : other_seen).push_back(x);
  }
  met = bench::reportCompleteness(p, other_seen, mesh, layer.voxelSize(), true, 0.0) && met;
  bench::reportCompleteness(p + "thin_parts.", thin_seen, mesh, layer.voxelSize(), false, 0.0);
  std::map<sim::Material, std::vector<mesh::SurfaceSample>> seen_by_material;
  for (const mesh::SurfaceSample& s : seen) {
    seen_by_material[world.structure.materials[s.triangle]].push_back(s);
  }
  for (const auto& [material, samples] : seen_by_material) {
    const mesh::RangeBand all =
        mesh::completenessByRange(samples, mesh, layer.voxelSize(), {}).back();
    bench::info(p + "material_" + sim::materialName(material) + ".completeness", all.fraction(),
                "fraction");
    bench::info(p + "material_" + sim::materialName(material) + ".seen_samples",
                static_cast<double>(all.seen), "samples");
  }
  bench::info(p + "map_memory_mb", layer.memoryBytes() / 1e6, "MB");
  bench::info(p + "process_peak_rss_mb", peakResidentMb(), "MB");
  return met;
}

// Open3D's VoxelBlockGrid on the same data (scripts/open3d_tsdf_bench.py, in a
// throwaway environment that scripts/bench prepares), when
// HULL_MODELLING_OPEN3D_PYTHON is set.
void runOpen3d(const std::vector<common::PointCloud>& sweeps,
               const tsdf::SensorPoseFunction& hull_T_sensor, const sim::World& world,
               const std::vector<mesh::SurfaceSample>& seen, const tsdf::IntegratorConfig& config,
               float voxel) {
  const char* python = std::getenv("HULL_MODELLING_OPEN3D_PYTHON");
  const char* script = std::getenv("HULL_MODELLING_OPEN3D_SCRIPT");
  if (!python || !script) {
    std::printf("Open3D skipped (HULL_MODELLING_OPEN3D_PYTHON not set; scripts/bench sets it)\n");
    return;
  }
  const std::string sweeps_path = "/tmp/hull_modelling_bench_tsdf_sweeps.bin";
  const std::string truth_path = "/tmp/hull_modelling_bench_tsdf_truth.ply";
  const std::string seen_path = "/tmp/hull_modelling_bench_tsdf_seen.ply";
  std::FILE* out = std::fopen(sweeps_path.c_str(), "wb");
  if (!out) {
    std::printf("Open3D skipped: cannot write %s\n", sweeps_path.c_str());
    return;
  }
  bool started = false;
  for (const common::PointCloud& sweep : sweeps) {
    const Eigen::Isometry3d pose = hull_T_sensor(sweep.stamp);
    started = started || pose.translation().z() > config.height_threshold;
    if (!started) continue;
    const common::PointCloud deskewed = tsdf::deskewSweep(sweep, hull_T_sensor);
    std::vector<float> xyz;
    for (size_t i = 0; i < deskewed.size(); ++i) {
      const float range = deskewed.points[i].norm();
      if (!deskewed.isValid(i) || range < config.robot_radius || range > config.max_range) continue;
      xyz.insert(xyz.end(), deskewed.points[i].data(), deskewed.points[i].data() + 3);
    }
    const uint32_t n = static_cast<uint32_t>(xyz.size() / 3);
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> m = pose.matrix();
    std::fwrite(&n, 4, 1, out);
    std::fwrite(m.data(), 8, 16, out);
    std::fwrite(xyz.data(), 4, xyz.size(), out);
  }
  std::fclose(out);
  common::writePly(truth_path, world.structure.mesh);
  common::PointCloud samples;
  for (const mesh::SurfaceSample& s : seen) samples.push_back(s.point);
  common::writePly(seen_path, samples);
  char prefix[64];
  std::snprintf(prefix, sizeof prefix, "open3d.voxel_%03.0fmm.", voxel * 1000.0f);
  const std::string command = std::string(python) + " " + script + " " + sweeps_path + " " +
                              truth_path + " " + seen_path + " " + prefix + " " +
                              std::to_string(voxel);
  if (std::system(command.c_str()) != 0) std::printf("Open3D failed: %s\n", command.c_str());
}

struct Case {
  const char* name;
  const char* world;
  double standoff;  ///< m from the structure
  uint32_t seed;
  bool timed;  ///< speed targets
};

// One survey at both voxel sizes; returns whether every target was met.
bool runCase(const Case& k, double duration) {
  const bench::RecordedSurvey survey(
      bench::RecordedSurvey::makeConfig(k.world, duration, k.standoff, k.seed));
  const bench::SurveyRecorder& rec = survey.rec;
  const tsdf::SensorPoseFunction& hull_T_sensor = survey.hull_T_sensor;
  const sim::World& world = survey.simulator.world();
  const tsdf::IntegratorConfig config = integratorConfig();
  mesh::SeenSurface seen_surface(world.structure.mesh, 0.05f, 0.05f);

  bool all_met = true;
  for (const auto& [voxel, target] : {std::pair<float, double>{0.15f, 20.0}, {0.10f, 30.0}}) {
    tsdf::TsdfLayer layer(voxel, 16);
    tsdf::TsdfIntegrator integrator(&layer, config);
    std::vector<double> times;
    size_t rays = 0, updates = 0, below = 0;
    for (const common::PointCloud& sweep : rec.sweeps) {
      const auto t0 = std::chrono::steady_clock::now();
      tsdf::IntegrationStats s;
      try {
        s = integrator.integrateSweep(sweep, hull_T_sensor);
      } catch (const common::Error& e) {
        std::printf("sweep at %.3f skipped: %s\n", sweep.stamp, e.what());
        continue;
      }
      const auto t1 = std::chrono::steady_clock::now();
      if (s.integrated == 0) {
        below += s.skipped_below_height > 0;
        continue;
      }
      // What the integrated sweeps saw (the same at both sizes).
      if (voxel == 0.15f) {
        bench::addSweepToSeenSurface(sweep, hull_T_sensor, config.robot_radius, config.max_range,
                                     &seen_surface);
      }
      times.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      rays += s.integrated;
      updates += s.voxel_updates;
    }
    char name[96];
    std::snprintf(name, sizeof name, "tsdf.%s.voxel_%03.0fmm.", k.name, voxel * 1000.0f);
    const std::string p = name;
    bench::info(p + "sweeps_integrated", static_cast<double>(times.size()), "sweeps");
    bench::info(p + "sweeps_below_height", static_cast<double>(below), "sweeps");
    bench::info(p + "rays_per_sweep", times.empty() ? 0.0 : double(rays) / times.size(), "rays");
    bench::info(p + "voxel_updates_per_sweep", times.empty() ? 0.0 : double(updates) / times.size(),
                "updates");
    const double median = times.empty() ? 1e9 : common::percentile(times, 0.5);
    if (k.timed) {
      all_met = bench::report(p + "median_ms", median, "ms", target, false) && all_met;
    } else {
      bench::info(p + "median_ms", median, "ms");
    }
    bench::info(p + "p95_ms", common::percentile(times, 0.95), "ms");
    bench::info(p + "blocks", static_cast<double>(layer.blockCount()), "blocks");
    bench::info(p + "memory_mb", layer.memoryBytes() / 1e6, "MB");
    if (voxel == 0.15f) {
      bench::info("tsdf." + std::string(k.name) + ".seen_surface_fraction",
                  double(seen_surface.seenCount()) / seen_surface.sampleCount(), "fraction");
    }
    all_met = evaluateMesh(layer, world, seen_surface.seenSamples(), p, voxel <= 0.10f) && all_met;
    if (k.timed && voxel <= 0.10f) {
      runOpen3d(rec.sweeps, hull_T_sensor, world, seen_surface.seenSamples(), config, voxel);
    }
  }
  return all_met;
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 60.0;
  const Case cases[] = {{"hull", "hull", sim::MissionConfig().standoff, 1, true},
                        {"hull_16m", "hull", 16.0, 2, false},
                        {"tank", "tank", sim::MissionConfig().standoff, 3, false}};
  const std::string only = argc > 2 ? argv[2] : "";
  bool all_met = true;
  for (const Case& k : cases) {
    if (only.empty() || only == k.name) all_met = runCase(k, duration) && all_met;
  }
  return all_met ? 0 : 1;
}
