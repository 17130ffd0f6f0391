// Accuracy and completeness of the model built from our own LiDAR odometry with
// ICP against the TSDF, on simulated 60 s MAV surveys of the hull (calm harbour:
// the tide lifts the ship, no waves) and of the storage tank (64x1024 sweeps),
// fused at 0.10 m voxels (and at 0.15 m with ICP); the mesh aligned to `hull` by
// Umeyama on the trajectory.
//   targets (hull and tank, 0.10 m): mean distance of the mesh vertices within
//           0.5 m of the true structure to its surface < 0.010 m, 95 % < 0.025 m
//           (hull: mean < 0.045 m as before; the Voxblox-based system's field
//           result is 0.10 m); the mesh within a voxel of at least 98.5 % of the
//           structure surface the LiDAR saw (sampled uniformly on the true surface,
//           seen where a return fell within 5 cm; parts thinner than 12 cm apart),
//           at 0.10 and 0.15 m.
//   target (hull): median CPU time ICP adds per sweep < 5 ms (deskewing the points
//           for it included; against the same pipeline without ICP).
// The maps are those of IntegratorConfig::forLidar() (distances along the normals
// over each return's footprint), as the node and offline_model build them.
// Also reported: completeness by distance band, the accuracy of the parts thicker
// than 12 cm apart, the same without ICP, ICP against a map of distances along the
// rays and against one without footprints, the same map along the true poses in
// `hull` (the floor of what the poses can give), the ICP wall time per sweep, and
// a drifting odometry (true poses with a random-walk drift, sim::DriftModel) with
// and without ICP: its absolute trajectory error before and after.
// Usage: bench_tsdf_icp [SECONDS [WORLD]]  (simulated survey length, default 60;
// one world only: hull or tank)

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
#include "hull_modelling/mesh/completeness.h"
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
  Pipeline(std::string n, bool with_icp, double pad_height, float voxel = 0.10f,
           tsdf::IntegratorConfig c = tsdf::IntegratorConfig::forLidar())
      : name(std::move(n)),
        layer(voxel, 16),
        integrator(&layer, withPad(c, pad_height)),
        icp(layer, tsdf::TsdfIcpConfig()),
        use_icp(with_icp) {}

  static tsdf::IntegratorConfig withPad(tsdf::IntegratorConfig c, double pad_height) {
    c.height_threshold = static_cast<float>(pad_height + 1.5);  // 1.5 m above the pad
    return c;
  }

  /// Fuses a sweep along odom_T_sensor(t); `odom_T_base` at its stamp is recorded.
  void fuse(const common::PointCloud& sweep, const tsdf::SensorPoseFunction& odom_T_sensor,
            const Eigen::Isometry3d& base_T_sensor) {
    const double t0 = bench::threadSeconds();
    const tsdf::IcpIntegrationResult r = tsdf::integrateWithIcp(
        sweep, odom_T_sensor, use_icp ? &icp : nullptr, &correction, &integrator);
    cpu_ms.push_back(1e3 * (bench::threadSeconds() - t0));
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
      : seen(sim.world().structure.mesh, 0.05f, 0.05f),
        sim_(sim),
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
    pipelines.emplace_back(std::make_unique<Pipeline>("odometry_icp_150mm", true, 0.0, 0.15f));
    // ICP against other maps: along the rays (the former default), and along the
    // normals without footprints.
    tsdf::IntegratorConfig rays = tsdf::IntegratorConfig::forLidar();
    rays.normal_distance = false;
    pipelines.emplace_back(
        std::make_unique<Pipeline>("odometry_icp_ray_map", true, 0.0, 0.10f, rays));
    tsdf::IntegratorConfig lone = tsdf::IntegratorConfig::forLidar();
    lone.normal_footprint = false;
    pipelines.emplace_back(
        std::make_unique<Pipeline>("odometry_icp_no_footprint", true, 0.0, 0.10f, lone));
    // The floor: the true poses in `hull`.
    const double start = sim.startTime();
    const double pad_in_hull =
        (sim::earthTHull(sim.world(), motion, start).inverse() * sim.trajectory().state(start).pose)
            .translation()
            .z();
    pipelines.emplace_back(std::make_unique<Pipeline>("true_poses", false, pad_in_hull));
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
    pipelines[7]->fuse(s, hullTSensor(), base_T_sensor_);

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
  mesh::SeenSurface seen;  ///< what the sweeps fused along our odometry saw

 private:
  void fuseOdometry(const common::PointCloud& sweep, double slack) {
    const common::Trajectory& odom = odometry_->trajectory();
    if (odom.empty() || sweep.stamp < odom.startTime()) return;
    const tsdf::SensorPoseFunction pose_at =
        tsdf::trajectoryPoseFunction(odom, base_T_sensor_, slack);
    pipelines[0]->fuse(sweep, pose_at, base_T_sensor_);
    pipelines[1]->fuse(sweep, pose_at, base_T_sensor_);
    for (size_t k : {4, 5, 6}) pipelines[k]->fuse(sweep, pose_at, base_T_sensor_);
    if (pipelines[0]->integrator.integrationStarted()) {
      const tsdf::IntegratorConfig& c = pipelines[0]->integrator.config();
      bench::addSweepToSeenSurface(sweep, hullTSensor(), c.robot_radius, c.max_range, &seen);
    }
  }

  /// The true sensor pose in `hull` at any time.
  tsdf::SensorPoseFunction hullTSensor() const {
    return [this](double t) {
      return sim::earthTHull(sim_.world(), motion_, t).inverse() * sim_.trajectory().state(t).pose *
             base_T_sensor_;
    };
  }

  const sim::SurveySimulator& sim_;
  const sim::VesselMotionConfig& motion_;
  Eigen::Isometry3d base_T_sensor_;
  sim::DriftModel drift_;
  std::unique_ptr<odometry::LidarOdometry> odometry_;
  std::unique_ptr<common::PointCloud> previous_;
  std::vector<double> odometry_seconds_;
};

/// RMS rotation error (deg) of `estimate`, taken to the reference's frame by
/// `reference_T_estimate`, and of its tilt alone (the angle between z axes).
std::pair<double, double> rotationErrors(const common::Trajectory& estimate,
                                         const common::Trajectory& reference,
                                         const Eigen::Isometry3d& reference_T_estimate) {
  double all = 0.0, tilt = 0.0;
  size_t n = 0;
  for (const common::StampedPose& e : estimate.poses()) {
    const std::optional<common::StampedPose> r = reference.at(e.stamp, 1e-6);
    if (!r) continue;
    const Eigen::Matrix3d est = reference_T_estimate.linear() * e.rotation.toRotationMatrix();
    const Eigen::Matrix3d ref = r->rotation.toRotationMatrix();
    const double a = Eigen::AngleAxisd(ref.transpose() * est).angle();
    const double b = std::acos(std::clamp(est.col(2).dot(ref.col(2)), -1.0, 1.0));
    all += a * a;
    tilt += b * b;
    ++n;
  }
  if (n == 0) return {0.0, 0.0};
  return {std::sqrt(all / n) * 180.0 / M_PI, std::sqrt(tilt / n) * 180.0 / M_PI};
}

/// The mesh of a pipeline's map.
common::TriangleMesh meshOf(Pipeline& p) {
  tsdf::MesherConfig c = tsdf::MesherConfig::forLidar();
  if (!p.integrator.config().normal_distance) c.max_crossing_jump_voxels = 0.0f;  // ray map
  tsdf::MeshIntegrator mesher(&p.layer, c);
  mesher.update(false);
  return mesher.combinedMesh();
}

// One survey through every pipeline; returns whether every target was met.
bool runCase(const char* world, uint32_t seed, double duration) {
  sim::SurveyConfig config;
  config.world = world;
  config.scenario = "mav";
  config.duration = duration;
  config.seed = seed;
  config.mav_camera_rate = 0.0;
  // A calm harbour, as for the odometry targets: the tide lifts the ship, no waves.
  config.motion.stopWaves();
  sim::SurveySimulator simulator(config);
  Sink sink(simulator, config.motion, config.mav_T_lidar);
  const common::Stopwatch watch;
  simulator.run(sink);
  sink.finish();
  std::printf("%s: %zu sweeps over %.1f s simulated, processed in %.1f s\n", world,
              sink.truth_hull.size(), duration, watch.seconds());
  const bool hull = std::string(world) == "hull";
  const std::string w = std::string("tsdf_icp.") + world + ".";

  const mesh::ClosestPointQuery truth(simulator.world().structure.mesh);
  const mesh::ClosestPointQuery surroundings(bench::surroundingsInHull(simulator.world()));
  // The seen surface a voxel grid can represent (targets), and the thin parts.
  const std::vector<bool> thin_triangle =
      bench::thinTriangles(simulator.world().structure.mesh, 0.12f);
  std::vector<mesh::SurfaceSample> seen, thin_seen;
  for (const mesh::SurfaceSample& x : sink.seen.seenSamples()) {
    (thin_triangle[x.triangle] ? thin_seen : seen).push_back(x);
  }
  bool all_met = true;
  for (const auto& p : sink.pipelines) {
    const std::string prefix = w + p->name + ".";
    // The pipeline's world frame to `hull`: Umeyama on its trajectory.
    const common::TrajectoryError e =
        common::absoluteTrajectoryError(p->corrected, sink.truth_hull);
    const common::TriangleMesh mesh = meshOf(*p);
    const std::vector<bench::VertexError> errors =
        bench::vertexErrors(mesh, truth, e.alignment, &surroundings);
    const bench::DistanceSummary error = bench::summarize(errors);
    // No vertex near the structure: no model at all.
    const double mean = error.count > 0 ? error.mean : 1e9;
    const double p95 = error.count > 0 ? error.p95 : 1e9;
    bench::info(prefix + "ate_rmse_in_hull_frame", e.rmse, "m");
    const auto [rot, tilt] = rotationErrors(p->corrected, sink.truth_hull, e.alignment);
    bench::info(prefix + "rotation_rmse", rot, "deg");
    bench::info(prefix + "tilt_rmse", tilt, "deg");
    bench::info(prefix + "mesh_vertices_on_structure", static_cast<double>(error.count),
                "vertices");
    const bool ours = p->name == "odometry_icp";
    if (ours && hull) {
      all_met = bench::report("tsdf_odometry_icp_mean_0.5m", mean, "m", 0.045, false) && all_met;
    }
    if (ours) {
      all_met = bench::report(prefix + "mesh_mean_distance", mean, "m", 0.010, false) && all_met;
      all_met = bench::report(prefix + "mesh_p95_distance", p95, "m", 0.025, false) && all_met;
    } else {
      bench::info(prefix + "mesh_mean_distance", mean, "m");
      bench::info(prefix + "mesh_p95_distance", p95, "m");
    }
    // Beside them, the parts a voxel grid can represent (thicker than 12 cm).
    std::vector<double> other;
    for (const bench::VertexError& v : errors) {
      if (!thin_triangle[v.triangle]) other.push_back(v.distance);
    }
    const bench::DistanceSummary thick = bench::summarize(other);
    bench::info(prefix + "other_parts.mean_distance", thick.mean, "m");
    bench::info(prefix + "other_parts.p95_distance", thick.p95, "m");
    if (p->name.rfind("odometry", 0) == 0 || p->name == "true_poses") {
      // The field pipeline is targeted; the other maps with ICP are compared.
      const bool targeted = p->name == "odometry_icp" || p->name == "odometry_icp_150mm";
      all_met = bench::reportCompleteness(prefix, seen, mesh, p->layer.voxelSize(), false,
                                          targeted ? 0.985 : 0.0, e.alignment) &&
                all_met;
      bench::reportCompleteness(prefix + "thin_parts.", thin_seen, mesh, p->layer.voxelSize(),
                                false, 0.0, e.alignment);
    }
    if (p->use_icp) {
      bench::info(prefix + "icp_accepted", static_cast<double>(p->correction.accepted()), "sweeps");
      bench::info(prefix + "icp_rejected", static_cast<double>(p->correction.rejected()), "sweeps");
      // Wall time, which includes waiting for a core on a busy machine.
      bench::info(prefix + "icp_wall_median_ms", common::percentile(p->icp_ms, 0.5), "ms");
      bench::info(prefix + "icp_wall_p95_ms", common::percentile(p->icp_ms, 0.95), "ms");
      bench::info(prefix + "icp_median_iterations", common::percentile(p->icp_iterations, 0.5),
                  "iterations");
      std::printf("%s %s: ICP %s\n", world, p->name.c_str(), p->correction.summary().c_str());
    }
  }
  // CPU time ICP adds per sweep (one thread): against the same pipeline without it.
  const double added = medianExtra(sink.pipelines[0]->cpu_ms, sink.pipelines[1]->cpu_ms);
  if (hull) {
    all_met =
        bench::report("tsdf_icp.odometry_icp.icp_added_cpu_median_ms", added, "ms", 5.0, false) &&
        all_met;
  } else {
    bench::info(w + "odometry_icp.icp_added_cpu_median_ms", added, "ms");
  }
  bench::info(w + "drift_icp.icp_added_cpu_median_ms",
              medianExtra(sink.pipelines[2]->cpu_ms, sink.pipelines[3]->cpu_ms), "ms");
  // The drifting odometry lives in `earth` from the start pose on: its error
  // against the true poses in `earth`, without alignment, before and after ICP.
  const common::TrajectoryError before =
      common::absoluteTrajectoryError(sink.drifting_odometry, sink.truth_earth, false);
  const common::TrajectoryError after =
      common::absoluteTrajectoryError(sink.pipelines[2]->corrected, sink.truth_earth, false);
  bench::info(w + "drift.ate_rmse_before_icp", before.rmse, "m");
  bench::info(w + "drift.ate_max_before_icp", before.max, "m");
  bench::info(w + "drift.ate_rmse_after_icp", after.rmse, "m");
  bench::info(w + "drift.ate_max_after_icp", after.max, "m");
  const common::TrajectoryError odom =
      common::absoluteTrajectoryError(sink.odometryTrajectory(), sink.truth_hull);
  const common::TrajectoryError odom_icp =
      common::absoluteTrajectoryError(sink.pipelines[0]->corrected, sink.truth_hull);
  bench::info(w + "odometry.ate_rmse_in_hull_frame_before_icp", odom.rmse, "m");
  bench::info(w + "odometry.ate_rmse_in_hull_frame_after_icp", odom_icp.rmse, "m");
  return all_met;
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 60.0;
  const std::string only = argc > 2 ? argv[2] : "";
  bool all_met = true;
  if (only.empty() || only == "hull") all_met = runCase("hull", 1, duration) && all_met;
  if (only.empty() || only == "tank") all_met = runCase("tank", 2, duration) && all_met;
  return all_met ? 0 : 1;
}
