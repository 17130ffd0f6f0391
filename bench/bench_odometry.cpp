// Accuracy and speed of the LiDAR odometry on simulated 60 s MAV surveys of the
// hull and the tank, with edges only, with edges and planar points (the
// default; the targets apply to it) and with the default but no top edges. Edges alone hardly fix
// the height: LOAM edges picked along the horizontal scan rings lie on vertical structure (poles,
// corners, pipes); only the top edges of steep surfaces (a deck edge) fix it, and round the tank,
// whose top is out of view, there are few of them.
//   targets: ATE RMSE < 0.10 m and < 0.3 % of the distance flown, against the
//            trajectory in `hull` (the frame the structure is modelled in);
//            median time per 64x1024 sweep < 15 ms, 95th percentile < 30 ms (one core;
//            the map update runs in its own thread, as in the node, and is not timed).
// The error against the trajectory in `earth` (quays, ground) is reported beside it.
// The ATE targets hold where the scene is one rigid world: the hull in a calm
// harbour (the tide lifts the ship) and the tank. With the simulator's default
// waves (`hull_waves`) the moored ship heaves, rolls and pitches against the
// quays; its ATE is reported, its times are held to the targets. There a perfect
// odometry of the quays and the ground would still be off by
// `earth_trajectory_ate_rmse_in_hull_frame` (0.14 m) in `hull`: the ship's motion
// against the quays is what the alignment `hull -> odom` from marker sightings
// removes (DESIGN.md, one shared frame), not the odometry of one rigid world.
// Usage: bench_odometry [SECONDS] [hull|tank|hull_waves|all] [SEED]; with
// HULL_MODELLING_BENCH_TRAJECTORIES=DIR the estimates and the truths are written there as TUM.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "hull_modelling/common/trajectory.h"

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/sim/survey.h"

using namespace hull_modelling;

namespace {

struct Variant {
  std::string name;
  std::unique_ptr<odometry::LidarOdometry> odom;
  std::vector<double> times;
  size_t tracked = 0, weak = 0;  ///< sweeps registered; of them, with a weak direction
};

class Sink : public sim::SurveySink {
 public:
  Sink(std::vector<Variant>* variants, const sim::World* world,
       const sim::VesselMotionConfig* motion)
      : variants_(variants), world_(world), motion_(motion) {}
  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    if (dump) {
      // Valid points and their times for KISS-ICP (see scripts/kiss_icp_bench.py).
      std::vector<float> values;
      for (size_t i = 0; i < sweep.size(); ++i) {
        if (!sweep.isValid(i)) continue;
        const Eigen::Vector3f& q = sweep.points[i];
        values.insert(values.end(), {q.x(), q.y(), q.z(), static_cast<float>(sweep.time[i])});
      }
      const uint32_t n = static_cast<uint32_t>(values.size() / 4);
      std::fwrite(&n, 4, 1, dump);
      std::fwrite(&sweep.stamp, 8, 1, dump);
      std::fwrite(values.data(), 4, values.size(), dump);
    }
    for (Variant& v : *variants_) {
      // CPU time of this thread: the odometry's own core, whatever else runs.
      const double t0 = bench::threadSeconds();
      const odometry::OdometryResult r = v.odom->process(sweep);
      if (r.status == odometry::OdometryResult::Status::kTracking) {
        ++v.tracked;
        v.weak += r.weak.count > 0;
      }
      v.times.push_back(bench::threadSeconds() - t0);
      v.odom->waitForMapping();  // keep the runs comparable: the map is never late
    }
  }
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double stamp, const Eigen::Isometry3d& p) override {
    truth.push_back(common::StampedPose::fromTransform(stamp, p));
    earth_truth.push_back(
        common::StampedPose::fromTransform(stamp, sim::earthTHull(*world_, *motion_, stamp) * p));
  }
  std::FILE* dump = nullptr;       ///< sweeps for KISS-ICP, when it runs
  common::Trajectory truth;        ///< in `hull`, which moves with the tide and the waves
  common::Trajectory earth_truth;  ///< in `earth`, where the quays and the ground stand

 private:
  std::vector<Variant>* variants_;
  const sim::World* world_;
  const sim::VesselMotionConfig* motion_;
};

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 60.0;
  // Optional: only the named case; trajectories written as TUM into a folder.
  const std::string only = argc > 2 && std::string(argv[2]) != "all" ? argv[2] : "";
  const uint32_t seed = argc > 3 ? static_cast<uint32_t>(std::atoi(argv[3])) : 1;  // sensor noise
  const char* dump_dir = std::getenv("HULL_MODELLING_BENCH_TRAJECTORIES");
  bool all_met = true;
  // Three surveys: the hull in a calm harbour (only the tide lifts the ship), the
  // tank (on land: `hull` is `earth`), and the hull with the simulator's default
  // waves, where the moored ship heaves and rolls against the quays.
  struct Case {
    std::string name, world;
    bool waves;
  };
  for (const Case& k : {Case{"hull", "hull", false}, Case{"tank", "tank", false},
                        Case{"hull_waves", "hull", true}}) {
    if (!only.empty() && only != k.name) continue;
    const std::string world = k.name;
    sim::SurveyConfig config;
    config.world = k.world;
    config.seed = seed;
    if (!k.waves) config.motion.stopWaves();
    config.scenario = "mav";
    config.duration = duration;
    config.mav_camera_rate = 0.0;
    std::vector<Variant> variants;
    // Edges alone, the default (edges, top edges and planar points), and the
    // default without the top edges.
    for (const std::string name : {"edges", "edges+planes", "edges+planes_no_top_edges"}) {
      odometry::OdometryConfig oc;
      oc.base_T_sensor = config.mav_T_lidar;
      // As in the node: map updates run in their own thread, the odometry on one core.
      oc.asynchronous_mapping = true;
      oc.features.planes = name != "edges";
      if (name == "edges+planes_no_top_edges") oc.features.top_edges_per_sector = 0;
      variants.push_back(Variant{name, std::make_unique<odometry::LidarOdometry>(oc), {}});
    }
    sim::SurveySimulator simulator(config);
    Sink sink(&variants, &simulator.world(), &config.motion);
    // KISS-ICP (a Python package in a throwaway environment that scripts/bench
    // prepares) runs on the same sweeps when HULL_MODELLING_KISS_PYTHON is set.
    const char* kiss_python = std::getenv("HULL_MODELLING_KISS_PYTHON");
    const char* kiss_script = std::getenv("HULL_MODELLING_KISS_SCRIPT");
    const bool kiss = kiss_python && kiss_script && !k.waves;
    const std::string sweeps_path = "/tmp/hull_modelling_bench_sweeps_" + k.name + ".bin";
    const std::string truth_path = "/tmp/hull_modelling_bench_truth_" + k.name + ".tum";
    if (kiss) sink.dump = std::fopen(sweeps_path.c_str(), "wb");
    simulator.run(sink);
    if (sink.dump) {
      std::fclose(sink.dump);
      common::writeTum(truth_path, sink.truth);
      const std::string command = std::string(kiss_python) + " " + kiss_script + " " + sweeps_path +
                                  " " + truth_path + " odometry." + k.name + ". " +
                                  std::to_string(config.mav_T_lidar.translation().z());
      std::fflush(stdout);
      if (std::system(command.c_str()) != 0) std::printf("KISS-ICP failed on %s\n", k.name.c_str());
      std::remove(sweeps_path.c_str());
      std::remove(truth_path.c_str());
    } else if (!k.waves) {
      std::printf("KISS-ICP skipped (HULL_MODELLING_KISS_PYTHON not set; scripts/bench sets it)\n");
    }
    if (dump_dir) {
      const std::string d = std::string(dump_dir) + "/" + k.name + ".";
      common::writeTum(d + "truth_hull.tum", sink.truth);
      common::writeTum(d + "truth_earth.tum", sink.earth_truth);
      for (Variant& v : variants) common::writeTum(d + v.name + ".tum", v.odom->trajectory());
    }
    // An odometry that followed the quays and the ground perfectly (any odometry
    // of one rigid world at its best), judged in `hull`: what the ship's own motion
    // alone costs.
    bench::info("odometry." + world + ".earth_trajectory_ate_rmse_in_hull_frame",
                common::absoluteTrajectoryError(sink.earth_truth, sink.truth).rmse, "m");
    for (Variant& v : variants) {
      // The model is built in `hull`, which moves with the ship: the error that
      // matters is against the trajectory in `hull`. The LiDAR also sees the static
      // quays, ground and cranes; the error against `earth` tells which of the
      // two the odometry followed (in calm water they differ by the tide only).
      const common::TrajectoryError e =
          common::absoluteTrajectoryError(v.odom->trajectory(), sink.truth);
      const common::TrajectoryError in_earth =
          common::absoluteTrajectoryError(v.odom->trajectory(), sink.earth_truth);
      const std::string p = "odometry." + world + "." + v.name + ".";
      bench::info(p + "distance", e.path_length, "m");
      // Sweeps where the scene fixed some direction less than the motion prior.
      bench::info(p + "weak_sweeps_percent", 100.0 * v.weak / std::max<size_t>(1, v.tracked), "%");
      bench::info(p + "ate_rmse_in_earth_frame", in_earth.rmse, "m");
      bench::info(p + "ate_percent_in_earth_frame",
                  100.0 * in_earth.rmse / std::max(1e-9, in_earth.path_length), "%");
      // Edges alone are reported for information; the targets apply to edges+planes,
      // the ATE's in one rigid world only.
      const bool targeted = v.name == "edges+planes";
      auto check = [&](const std::string& name, double value, const std::string& unit,
                       double target, bool rigid_world_only = false) {
        if (!targeted || (rigid_world_only && k.waves)) {
          bench::info(p + name, value, unit);
          return true;
        }
        return bench::report(p + name, value, unit, target, false);
      };
      const bool ate = check("ate_rmse", e.rmse, "m", 0.10, true);
      const bool rel =
          check("ate_percent", 100.0 * e.rmse / std::max(1e-9, e.path_length), "%", 0.3, true);
      const bool med = check("median_ms", 1e3 * common::percentile(v.times, 0.5), "ms", 15.0);
      const bool p95 = check("p95_ms", 1e3 * common::percentile(v.times, 0.95), "ms", 30.0);
      all_met = all_met && ate && rel && med && p95;
    }
  }
  return all_met ? 0 : 1;
}
