// Accuracy of the hull model built from our own LiDAR odometry with ICP against
// the TSDF, on a simulated 60 s MAV survey of the hull (64x1024 sweeps, calm
// harbour: the tide lifts the ship, no waves), fused at 0.10 m voxels.
//   target: mean distance of the mesh vertices within 0.5 m of the true structure
//           to its surface < 0.045 m (the Voxblox-based system's field result is
//           0.10 m); mesh aligned to `hull` by Umeyama on the trajectory.
//   target: median CPU time ICP adds per sweep < 5 ms (deskewing the points for it
//           included; against the same pipeline without ICP).
// Also reported: the same without ICP, the ICP wall time per sweep, and a drifting
// odometry (true poses with a random-walk drift, sim::DriftModel) with and without
// ICP: its absolute trajectory error before and after.
// Usage: bench_tsdf_icp [SECONDS]  (simulated survey length, default 60)

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/icp.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"
#include "mesh_accuracy.h"
#include "survey_recorder.h"

using namespace hull_modelling;

namespace {

constexpr float kVoxel = 0.10f;

double threadSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/// Median over the sweeps of the CPU time `with` spent more than `without`.
double medianExtra(const std::vector<double>& with, const std::vector<double>& without) {
  std::vector<double> extra;
  for (size_t i = 0; i < std::min(with.size(), without.size()); ++i) {
    extra.push_back(with[i] - without[i]);
  }
  return common::percentile(extra, 0.5);
}

/// One mapping pipeline: a layer, its integrator, optionally ICP, and the poses.
struct Pipeline {
  /// `pad_height`: z of the take-off pad in the pipeline's world frame.
  Pipeline(std::string n, bool with_icp, double pad_height)
      : name(std::move(n)),
        layer(kVoxel, 16),
        integrator(&layer, integratorConfig(pad_height, with_icp)),
        icp(layer, tsdf::TsdfIcpConfig()),
        use_icp(with_icp) {}

  static tsdf::IntegratorConfig integratorConfig(double pad_height, bool with_icp) {
    tsdf::IntegratorConfig c = tsdf::IntegratorConfig::forLidar(with_icp);  // as offline_model
    c.height_threshold = static_cast<float>(pad_height + 1.5);              // 1.5 m above the pad
    return c;
  }

  /// Fuses a sweep along odom_T_sensor(t); `odom_T_base` at its stamp is recorded.
  void fuse(const common::PointCloud& sweep, const tsdf::SensorPoseFunction& odom_T_sensor,
            const Eigen::Isometry3d& base_T_sensor) {
    const double t0 = threadSeconds();
    const tsdf::IcpIntegrationResult r = tsdf::integrateWithIcp(
        sweep, odom_T_sensor, use_icp ? &icp : nullptr, &correction, &integrator);
    cpu_ms.push_back(1e3 * (threadSeconds() - t0));
    if (r.icp_run) {
      icp_ms.push_back(1e3 * r.icp.seconds);
      icp_iterations.push_back(r.icp.iterations);
    }
    corrected.push_back(common::StampedPose::fromTransform(
        sweep.stamp, r.world_T_sensor * base_T_sensor.inverse()));
  }

  std::string name;
  tsdf::TsdfLayer layer;
  tsdf::TsdfIntegrator integrator;
  tsdf::TsdfIcp icp;
  bool use_icp;
  tsdf::IcpCorrection correction;
  common::Trajectory corrected;  ///< world_T_base per fused sweep
  std::vector<double> icp_ms;
  std::vector<double> icp_iterations;
  /// CPU time of this thread per sweep (ICP, and the integrator's share).
  std::vector<double> cpu_ms;
};

/// Runs the pipelines on the sweeps as they are simulated.
class Sink : public sim::SurveySink {
 public:
  Sink(const sim::SurveySimulator& sim, const sim::VesselMotionConfig& motion,
       const Eigen::Isometry3d& base_T_sensor)
      : sim_(sim),
        motion_(motion),
        base_T_sensor_(base_T_sensor),
        drift_(sim::DriftConfig(), sim.startTime(), sim.endTime() + 1.0, 42) {
    odometry::OdometryConfig oc;
    oc.base_T_sensor = base_T_sensor;
    oc.asynchronous_mapping = false;  // reproducible
    odometry_ = std::make_unique<odometry::LidarOdometry>(oc);
    // The odom frame starts at base_link on the pad; the drifting one is `earth`.
    const double pad = sim.trajectory().state(sim.startTime()).pose.translation().z();
    pipelines.emplace_back(std::make_unique<Pipeline>("odometry_icp", true, 0.0));
    pipelines.emplace_back(std::make_unique<Pipeline>("odometry", false, 0.0));
    pipelines.emplace_back(std::make_unique<Pipeline>("drift_icp", true, pad));
    pipelines.emplace_back(std::make_unique<Pipeline>("drift", false, pad));
  }

  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    const common::PointCloud s = bench::lidarPart(sweep);

    const Eigen::Isometry3d earth_T_base = sim_.trajectory().state(s.stamp).pose;
    truth_hull.push_back(common::StampedPose::fromTransform(
        s.stamp, sim::earthTHull(sim_.world(), motion_, s.stamp).inverse() * earth_T_base));
    truth_earth.push_back(common::StampedPose::fromTransform(s.stamp, earth_T_base));

    // Drifting odometry in `earth`: drift(t) * earth_T_base(t), known at any time.
    const tsdf::SensorPoseFunction drifting = [this](double t) {
      return drift_.at(t) * sim_.trajectory().state(t).pose * base_T_sensor_;
    };
    drifting_odometry.push_back(
        common::StampedPose::fromTransform(s.stamp, drifting(s.stamp) * base_T_sensor_.inverse()));
    pipelines[2]->fuse(s, drifting, base_T_sensor_);
    pipelines[3]->fuse(s, drifting, base_T_sensor_);

    // Our odometry: a sweep is fused once the pose of the next one is known (its
    // columns reach up to that stamp).
    const common::Stopwatch watch;
    odometry_->process(s);
    odometry_seconds_.push_back(watch.seconds());
    if (previous_) fuseOdometry(*previous_, 0.01);
    previous_ = std::make_unique<common::PointCloud>(std::move(s));
  }
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double, const Eigen::Isometry3d&) override {}

  void finish() {
    if (previous_) fuseOdometry(*previous_, 0.2);
    previous_.reset();
  }

  const common::Trajectory& odometryTrajectory() const { return odometry_->trajectory(); }

  std::vector<std::unique_ptr<Pipeline>> pipelines;
  common::Trajectory truth_hull, truth_earth, drifting_odometry;

 private:
  void fuseOdometry(const common::PointCloud& sweep, double slack) {
    const common::Trajectory& odom = odometry_->trajectory();
    if (odom.empty() || sweep.stamp < odom.startTime()) return;
    const tsdf::SensorPoseFunction pose_at =
        tsdf::trajectoryPoseFunction(odom, base_T_sensor_, slack);
    pipelines[0]->fuse(sweep, pose_at, base_T_sensor_);
    pipelines[1]->fuse(sweep, pose_at, base_T_sensor_);
  }

  const sim::SurveySimulator& sim_;
  const sim::VesselMotionConfig& motion_;
  Eigen::Isometry3d base_T_sensor_;
  sim::DriftModel drift_;
  std::unique_ptr<odometry::LidarOdometry> odometry_;
  std::unique_ptr<common::PointCloud> previous_;
  std::vector<double> odometry_seconds_;
};

/// The distances of the mesh vertices within 0.5 m of the true structure, the
/// mesh taken to `hull` by `hull_T_world`.
bench::DistanceSummary meshError(Pipeline& p, const mesh::ClosestPointQuery& truth,
                                 const Eigen::Isometry3d& hull_T_world) {
  tsdf::MeshIntegrator mesher(&p.layer, tsdf::MesherConfig::forLidar(p.use_icp));
  mesher.update(false);
  return bench::summarize(bench::vertexErrors(mesher.combinedMesh(), truth, hull_T_world));
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 60.0;
  sim::SurveyConfig config;
  config.world = "hull";
  config.scenario = "mav";
  config.duration = duration;
  config.mav_camera_rate = 0.0;
  // A calm harbour, as for the odometry targets: the tide lifts the ship, no waves.
  config.motion.stopWaves();
  sim::SurveySimulator simulator(config);
  Sink sink(simulator, config.motion, config.mav_T_lidar);
  const common::Stopwatch watch;
  simulator.run(sink);
  sink.finish();
  std::printf("%zu sweeps over %.1f s simulated, processed in %.1f s\n", sink.truth_hull.size(),
              duration, watch.seconds());

  const mesh::ClosestPointQuery truth(simulator.world().structure.mesh);
  bool all_met = true;
  for (const auto& p : sink.pipelines) {
    const std::string prefix = "tsdf_icp." + p->name + ".";
    // The pipeline's world frame to `hull`: Umeyama on its trajectory.
    const common::TrajectoryError e =
        common::absoluteTrajectoryError(p->corrected, sink.truth_hull);
    const bench::DistanceSummary error = meshError(*p, truth, e.alignment);
    // No vertex near the structure: no model at all.
    const double mean = error.count > 0 ? error.mean : 1e9;
    bench::info(prefix + "ate_rmse_in_hull_frame", e.rmse, "m");
    bench::info(prefix + "mesh_vertices_on_structure", static_cast<double>(error.count),
                "vertices");
    bench::info(prefix + "mesh_p95_distance", error.p95, "m");
    if (p->name == "odometry_icp") {
      all_met = bench::report("tsdf_odometry_icp_mean_0.5m", mean, "m", 0.045, false) && all_met;
    } else {
      bench::info(prefix + "mesh_mean_distance", mean, "m");
    }
    if (p->use_icp) {
      bench::info(prefix + "icp_accepted", static_cast<double>(p->correction.accepted()), "sweeps");
      bench::info(prefix + "icp_rejected", static_cast<double>(p->correction.rejected()), "sweeps");
      // Wall time, which includes waiting for a core on a busy machine.
      bench::info(prefix + "icp_wall_median_ms", common::percentile(p->icp_ms, 0.5), "ms");
      bench::info(prefix + "icp_wall_p95_ms", common::percentile(p->icp_ms, 0.95), "ms");
      bench::info(prefix + "icp_median_iterations", common::percentile(p->icp_iterations, 0.5),
                  "iterations");
      std::printf("%s: ICP %s\n", p->name.c_str(), p->correction.summary().c_str());
    }
  }
  // CPU time ICP adds per sweep (one thread): against the same pipeline without it.
  all_met = bench::report("tsdf_icp.odometry_icp.icp_added_cpu_median_ms",
                          medianExtra(sink.pipelines[0]->cpu_ms, sink.pipelines[1]->cpu_ms), "ms",
                          5.0, false) &&
            all_met;
  bench::info("tsdf_icp.drift_icp.icp_added_cpu_median_ms",
              medianExtra(sink.pipelines[2]->cpu_ms, sink.pipelines[3]->cpu_ms), "ms");
  // The drifting odometry lives in `earth` from the start pose on: its error
  // against the true poses in `earth`, without alignment, before and after ICP.
  const common::TrajectoryError before =
      common::absoluteTrajectoryError(sink.drifting_odometry, sink.truth_earth, false);
  const common::TrajectoryError after =
      common::absoluteTrajectoryError(sink.pipelines[2]->corrected, sink.truth_earth, false);
  bench::info("tsdf_icp.drift.ate_rmse_before_icp", before.rmse, "m");
  bench::info("tsdf_icp.drift.ate_max_before_icp", before.max, "m");
  bench::info("tsdf_icp.drift.ate_rmse_after_icp", after.rmse, "m");
  bench::info("tsdf_icp.drift.ate_max_after_icp", after.max, "m");
  const common::TrajectoryError odom =
      common::absoluteTrajectoryError(sink.odometryTrajectory(), sink.truth_hull);
  const common::TrajectoryError odom_icp =
      common::absoluteTrajectoryError(sink.pipelines[0]->corrected, sink.truth_hull);
  bench::info("tsdf_icp.odometry.ate_rmse_in_hull_frame_before_icp", odom.rmse, "m");
  bench::info("tsdf_icp.odometry.ate_rmse_in_hull_frame_after_icp", odom_icp.rmse, "m");
  return all_met ? 0 : 1;
}
