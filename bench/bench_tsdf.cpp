// Speed of the TSDF integration on a simulated MAV hull survey: every 64x1024
// sweep is deskewed with the ground-truth poses and integrated (exact ray casting,
// 2 threads, 50 m range, no carving; IntegratorConfig::forLidar(false) and
// MesherConfig::forLidar(false), as offline_model --poses uses them).
//   targets: median time per sweep (deskew included) < 20 ms at 0.15 m voxels and
//            < 30 ms at 0.10 m on 2 cores; at 0.10 m the mesh vertices near the
//            structure lie within 0.012 m of it on average and 95 % within 0.025 m,
//            and the mesh covers at least 98 % of the structure surface the LiDAR saw.
// Usage: bench_tsdf [SECONDS]  (simulated survey length, default 60)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/mesh/closest_point.h"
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
// tangent plane of each return (normals from the sweep's grid), a band of one
// voxel behind the surface, and no cube across a jump of more than two voxels.
tsdf::IntegratorConfig integratorConfig() { return tsdf::IntegratorConfig::forLidar(false); }

tsdf::MesherConfig mesherConfig() { return tsdf::MesherConfig::forLidar(false); }

// A sample of the structure surface that the LiDAR saw: the closest true
// surface point of a return within the integrator's range limits, one per 5 cm cell.
struct SeenPoint {
  Eigen::Vector3f point;
  sim::Material material;
};

std::vector<SeenPoint> seenSurface(const std::vector<common::PointCloud>& sweeps,
                                   const tsdf::SensorPoseFunction& hull_T_sensor,
                                   const sim::World& world, const tsdf::IntegratorConfig& config) {
  const mesh::ClosestPointQuery truth(world.structure.mesh);
  const float cell = 0.05f;
  std::unordered_map<tsdf::Index3, SeenPoint, tsdf::Index3Hash> cells;
  for (size_t s = 0; s < sweeps.size(); s += 2) {
    const common::PointCloud& sweep = sweeps[s];
    for (size_t i = 0; i < sweep.size(); i += 3) {
      if (!sweep.isValid(i)) continue;
      const float range = sweep.points[i].norm();
      if (range < config.robot_radius || range > config.max_range) continue;  // never integrated
      const double t = sweep.stamp + (sweep.time.empty() ? 0.0 : sweep.time[i]);
      const Eigen::Vector3d p = hull_T_sensor(t) * sweep.points[i].cast<double>();
      const mesh::ClosestPoint c = truth.closest(p, 0.1);
      if (!c.found()) continue;  // the quays, the ground
      const Eigen::Vector3f q = c.point.cast<float>();
      const tsdf::Index3 key = (q / cell).array().floor().cast<int>();
      cells.emplace(key, SeenPoint{q, world.structure.materials[c.triangle]});
    }
  }
  std::vector<SeenPoint> out;
  out.reserve(cells.size());
  for (const auto& kv : cells) out.push_back(kv.second);
  return out;
}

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
// its surface; the quays and the ground are not part of the ground truth) and
// coverage (seen surface samples within one voxel of the mesh), with a
// breakdown by material.
bool evaluateMesh(tsdf::TsdfLayer& layer, const sim::World& world,
                  const std::vector<SeenPoint>& seen, const std::string& p) {
  tsdf::MeshIntegrator mesher(&layer, mesherConfig());
  mesher.update(false);
  const common::TriangleMesh mesh = mesher.combinedMesh();
  bench::info(p + "mesh_triangles", static_cast<double>(mesh.triangles.size()), "triangles");
  const mesh::ClosestPointQuery truth(world.structure.mesh);
  std::vector<double> distances, thin, thick;
  std::map<sim::Material, std::vector<double>> by_material;
  for (const bench::VertexError& e : bench::vertexErrors(mesh, truth)) {
    distances.push_back(e.distance);
    by_material[world.structure.materials[e.triangle]].push_back(e.distance);
    // Parts thinner than about a voxel (railings, posts: triangles with an edge
    // under 12 cm) cannot be represented by a 0.10 m TSDF; shown apart.
    const Eigen::Vector3i& t = world.structure.mesh.triangles[e.triangle];
    const auto& w = world.structure.mesh.vertices.points;
    const float shortest = std::min(
        {(w[t[0]] - w[t[1]]).norm(), (w[t[1]] - w[t[2]]).norm(), (w[t[2]] - w[t[0]]).norm()});
    (shortest < 0.12f ? thin : thick).push_back(e.distance);
  }
  const bench::DistanceSummary all = bench::summarize(distances);
  bench::info(p + "mesh_vertices_on_structure", static_cast<double>(all.count), "vertices");
  bool met = bench::report(p + "mesh_mean_distance", all.mean, "m", 0.012, false);
  met = bench::report(p + "mesh_p95_distance", all.p95, "m", 0.025, false) && met;
  for (const auto& [name, d] :
       {std::pair<const char*, const std::vector<double>&>{"thin_parts", thin},
        {"other_parts", thick}}) {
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

  const mesh::ClosestPointQuery model(mesh);
  std::vector<Eigen::Vector3f> points;
  points.reserve(seen.size());
  for (const SeenPoint& s : seen) points.push_back(s.point);
  const std::vector<double> to_mesh = model.distances(points, 1.0);
  size_t covered = 0;
  std::map<sim::Material, std::pair<size_t, size_t>> cover_by_material;
  for (size_t i = 0; i < seen.size(); ++i) {
    const bool ok = to_mesh[i] <= layer.voxelSize();
    covered += ok;
    auto& c = cover_by_material[seen[i].material];
    c.first += ok;
    ++c.second;
  }
  bench::info(p + "seen_surface_samples", static_cast<double>(seen.size()), "samples");
  met = bench::report(p + "coverage", seen.empty() ? 0.0 : double(covered) / seen.size(),
                      "fraction", 0.98, true) &&
        met;
  for (const auto& [material, c] : cover_by_material) {
    bench::info(p + "material_" + sim::materialName(material) + ".coverage",
                double(c.first) / c.second, "fraction");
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
               const std::vector<SeenPoint>& seen, const tsdf::IntegratorConfig& config,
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
  for (const SeenPoint& s : seen) samples.push_back(s.point);
  common::writePly(seen_path, samples);
  char prefix[64];
  std::snprintf(prefix, sizeof prefix, "open3d.voxel_%03.0fmm.", voxel * 1000.0f);
  const std::string command = std::string(python) + " " + script + " " + sweeps_path + " " +
                              truth_path + " " + seen_path + " " + prefix + " " +
                              std::to_string(voxel);
  if (std::system(command.c_str()) != 0) std::printf("Open3D failed: %s\n", command.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 60.0;
  const bench::RecordedHullSurvey survey(duration);
  const bench::SurveyRecorder& rec = survey.rec;
  const tsdf::SensorPoseFunction& hull_T_sensor = survey.hull_T_sensor;
  const sim::SurveySimulator& simulator = survey.simulator;
  const std::vector<SeenPoint> seen =
      seenSurface(rec.sweeps, hull_T_sensor, simulator.world(), integratorConfig());

  bool all_met = true;
  for (const auto& [voxel, target] : {std::pair<float, double>{0.15f, 20.0}, {0.10f, 30.0}}) {
    tsdf::TsdfLayer layer(voxel, 16);
    tsdf::TsdfIntegrator integrator(&layer, integratorConfig());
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
      times.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      rays += s.integrated;
      updates += s.voxel_updates;
    }
    char name[64];
    std::snprintf(name, sizeof name, "tsdf.voxel_%03.0fmm.", voxel * 1000.0f);
    const std::string p = name;
    bench::info(p + "sweeps_integrated", static_cast<double>(times.size()), "sweeps");
    bench::info(p + "sweeps_below_height", static_cast<double>(below), "sweeps");
    bench::info(p + "rays_per_sweep", times.empty() ? 0.0 : double(rays) / times.size(), "rays");
    bench::info(p + "voxel_updates_per_sweep", times.empty() ? 0.0 : double(updates) / times.size(),
                "updates");
    const bool met =
        !times.empty() &&
        bench::report(p + "median_ms", common::percentile(times, 0.5), "ms", target, false);
    if (times.empty()) bench::report(p + "median_ms", 1e9, "ms", target, false);
    bench::info(p + "p95_ms", common::percentile(times, 0.95), "ms");
    bench::info(p + "blocks", static_cast<double>(layer.blockCount()), "blocks");
    bench::info(p + "memory_mb", layer.memoryBytes() / 1e6, "MB");
    if (voxel <= 0.10f) {
      const bool accurate = evaluateMesh(layer, simulator.world(), seen, p);
      all_met = all_met && accurate;
    }
    all_met = all_met && met;
  }
  runOpen3d(rec.sweeps, hull_T_sensor, simulator.world(), seen, integratorConfig(), 0.10f);
  return all_met ? 0 : 1;
}
