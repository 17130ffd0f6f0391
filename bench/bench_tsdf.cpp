// Speed of the TSDF integration on a simulated MAV hull survey: every 64x1024
// sweep is deskewed with the ground-truth poses and integrated (exact ray casting,
// 2 threads, 50 m range, no carving).
//   targets: median time per sweep (deskew included) < 20 ms at 0.15 m voxels and
//            < 30 ms at 0.10 m on 2 cores.
// Usage: bench_tsdf [SECONDS]  (simulated survey length, default 15)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"

using namespace hull_modelling;

namespace {

// Keeps the sweeps (points and times only) and the true poses.
class Recorder : public sim::SurveySink {
 public:
  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    common::PointCloud s;
    s.stamp = sweep.stamp;
    s.frame_id = sweep.frame_id;
    s.width = sweep.width;
    s.height = sweep.height;
    s.points = sweep.points;
    s.time = sweep.time;
    s.intensity = sweep.intensity;
    sweeps.push_back(std::move(s));
  }
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double stamp, const Eigen::Isometry3d& p) override {
    truth.push_back(common::StampedPose::fromTransform(stamp, p));
  }
  std::vector<common::PointCloud> sweeps;
  common::Trajectory truth;
};

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 15.0;
  sim::SurveyConfig config;
  config.world = "hull";
  config.scenario = "mav";
  config.duration = duration;
  config.mav_camera_rate = 0.0;
  Recorder rec;
  sim::SurveySimulator simulator(config);
  simulator.run(rec);
  const sim::RayCaster caster(simulator.world());
  const tsdf::SensorPoseFunction hull_T_sensor =
      tsdf::trajectoryPoseFunction(rec.truth, config.mav_T_lidar, 0.05);
  std::printf("%zu sweeps of %ux%u over %.1f s\n", rec.sweeps.size(),
              rec.sweeps.empty() ? 0u : rec.sweeps[0].height,
              rec.sweeps.empty() ? 0u : rec.sweeps[0].width, duration);

  bool all_met = true;
  for (const auto& [voxel, target] : {std::pair<float, double>{0.15f, 20.0}, {0.10f, 30.0}}) {
    tsdf::TsdfLayer layer(voxel, 16);
    tsdf::IntegratorConfig ic;  // defaults: 3.5 voxels, 50 m, 0.55 m, 1.5 m, 2 threads
    tsdf::TsdfIntegrator integrator(&layer, ic);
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
    // Accuracy of the mesh on the structure: distance from each vertex within
    // 0.5 m of the true structure to its surface (the quays and the ground are
    // not part of the ground truth and are left out).
    tsdf::MeshIntegrator mesher(&layer);
    mesher.update(false);
    const common::TriangleMesh mesh = mesher.combinedMesh();
    std::vector<double> distances;
    for (const Eigen::Vector3f& v : mesh.vertices.points) {
      const double d = caster.distanceToStructure(v.cast<double>(), 0.5);
      if (std::isfinite(d)) distances.push_back(d);
    }
    double mean = 0.0;
    for (double d : distances) mean += d;
    mean = distances.empty() ? 0.0 : mean / distances.size();
    bench::info(p + "mesh_vertices_on_structure", static_cast<double>(distances.size()),
                "vertices");
    bench::info(p + "mesh_mean_distance", mean, "m");
    bench::info(p + "mesh_p95_distance", common::percentile(distances, 0.95), "m");
    all_met = all_met && met;
  }
  return all_met ? 0 : 1;
}
