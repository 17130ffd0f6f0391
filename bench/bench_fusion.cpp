// Monocular visual odometry (MonoOdometry) on the simulated AUV's camera, and
// the sonar's scale for it (SonarCameraScale), over two 60 s stretches of the
// hull mission (seed 1 from the start; seed 2 from 240 s on, the second pass),
// at the simulator's camera rate (5 Hz) and ping rate (10 Hz).
// Odometry targets: 640 x 480 mono at 30 frames per second on one core (the
//   median time per image, in the thread's CPU time, under 33 ms); one map
//   throughout; the trajectory error after a similarity alignment below 1 % of
//   the distance travelled.
// Scale, with 20 % of the acoustic returns made outliers (a range anywhere
// from 0.3 to 5 m) and the odometry's scale made to jump by 25 % halfway:
//   targets: the estimate within 2 % of the true scale from 10 s on (the true
//   scale at a time: that of the similarity aligning the odometry's last 5 s,
//   or more while the camera moved less than 1 m, to the truth); the jump
//   followed (within 2 % of the true scale just before it times the jump) in
//   3 s; the metric
//   trajectory, rigidly aligned (no scale fitted), within 3 % of the distance;
//   the scale update (matching and estimate, the sonar's detection apart)
//   under 1 ms per ping. Beside it, the odometry without the jump and with the
//   true scale of its first 10 s applied throughout (what a single-beam
//   echosounder would give at best).
// Usage: bench_fusion [SECONDS]  (length of each stretch, default 60)

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "bench_support.h"

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/fusion/sonar_camera_scale.h"
#include "hull_modelling/sim/auv_recording.h"
#include "hull_modelling/sim/sonar_ping.h"

namespace hm = hull_modelling;

namespace {

// The true scale at t: that of the similarity aligning the odometry's camera
// positions of the last 5 s up to t to the true ones (the span the estimate's
// window sees), or of as many more seconds, up to 15, as the camera needs to
// have moved 1 m; on t's side of the jump. 0 when it moved less.
double trueScale(const std::vector<std::pair<double, hm::fusion::MonoFrame>>& frames,
                 const hm::common::Trajectory& truth, double t, double jump_time, double jump) {
  std::vector<const std::pair<double, hm::fusion::MonoFrame>*> back;
  double moved = 0.0;
  for (auto it = frames.rbegin(); it != frames.rend(); ++it) {
    const double stamp = it->first;
    if (!it->second.has_pose || stamp > t) continue;
    if ((stamp < jump_time) != (t < jump_time) || t - stamp > 15.0) break;
    if (!back.empty()) {
      moved += (truth.at(stamp)->translation - truth.at(back.back()->first)->translation).norm();
    }
    back.push_back(&*it);
    if (t - stamp >= 5.0 && moved >= 1.0) break;
  }
  if (moved < 1.0 || back.size() < 10) return 0.0;
  hm::common::Trajectory window;
  for (auto it = back.rbegin(); it != back.rend(); ++it) {
    window.push_back(
        hm::common::StampedPose::fromTransform((*it)->first, (*it)->second.world_T_camera));
  }
  const hm::common::TrajectoryError e =
      hm::common::absoluteTrajectoryError(window, truth, true, true);
  // After the jump the odometry's distances shrink by `jump`: its scale grows.
  return e.scale * (t >= jump_time ? jump : 1.0);
}

bool scaleChain(const std::string& p, const hm::sim::AuvRecording& rec,
                const std::vector<std::pair<double, hm::fusion::MonoFrame>>& vo,
                const hm::common::Trajectory& truth) {
  if (vo.empty() || rec.pings.empty()) return false;
  const hm::sim::SurveyConfig& c = rec.config();
  const Eigen::Isometry3d camera_T_sonar = c.auvTCamera().inverse() * c.auvTSonar();
  hm::fusion::SonarCameraScaleConfig sc;
  sc.vertical_aperture = c.sonar.vertical_aperture;
  hm::fusion::SonarCameraScale fusion(rec.cameraModel(), camera_T_sonar, sc);
  const hm::sonar::PingDetector detector(sc.detector);
  // The odometry's scale jumps halfway: its translations shrink by 1 / 1.25.
  const double start = vo.front().first, end = vo.back().first;
  const double jump_time = start + 0.5 * (end - start), jump = 1.25;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0), anywhere(0.3, 5.0);
  const auto outliers = [&](std::vector<hm::fusion::AcousticReturn>* r) {
    for (hm::fusion::AcousticReturn& a : *r) {
      if (u(rng) < 0.2) a.range = anywhere(rng);
    }
  };
  size_t next_frame = 0;
  std::vector<double> update_ms;
  double worst = 0.0, followed = -1.0;
  const double before = trueScale(vo, truth, jump_time - 1e-3, jump_time, jump);
  bool after_jump_ok = false;
  hm::common::Trajectory metric;
  double used = 0, pings = 0;
  for (const auto& [stamp, sim_ping] : rec.pings) {
    for (; next_frame < vo.size() && vo[next_frame].first <= stamp; ++next_frame) {
      hm::fusion::MonoFrame f = vo[next_frame].second;
      if (vo[next_frame].first >= jump_time) {
        f.world_T_camera.translation() /= jump;
        for (hm::fusion::TrackedFeature& t : f.features) t.point /= jump;
      }
      fusion.addFrame(vo[next_frame].first, f);
      if (const auto m = fusion.metricPose()) {
        metric.push_back(hm::common::StampedPose::fromTransform(vo[next_frame].first, *m));
      }
    }
    const hm::sonar::Ping ping = hm::sim::toSonarPing(sim_ping, stamp);
    const double t0 = hm::bench::threadSeconds();
    const hm::fusion::ScaleUpdate up = fusion.addPing(ping, outliers);
    const double total = hm::bench::threadSeconds() - t0;
    const double t1 = hm::bench::threadSeconds();
    detector.detect(ping);
    const double detection = hm::bench::threadSeconds() - t1;
    update_ms.push_back(1e3 * std::max(0.0, total - detection));
    ++pings;
    used += up.used;
    if (!up.estimate.valid) continue;
    const double truth_scale = trueScale(vo, truth, stamp, jump_time, jump);
    if (!(truth_scale > 0) && !(stamp >= jump_time && !after_jump_ok)) continue;
    const double error = truth_scale > 0 ? std::abs(up.estimate.scale / truth_scale - 1.0) : 0.0;
    if (stamp < jump_time && stamp >= start + 10.0) worst = std::max(worst, error);
    // The jump is followed from the first ping after it within 2 % of the true
    // scale just before it times the jump.
    if (stamp >= jump_time && !after_jump_ok && before > 0 &&
        std::abs(up.estimate.scale / (before * jump) - 1.0) <= 0.02) {
      after_jump_ok = true;
      followed = stamp - jump_time;
    }
    if (after_jump_ok && stamp >= jump_time + 3.0) worst = std::max(worst, error);
  }
  std::sort(update_ms.begin(), update_ms.end());
  bool met = hm::bench::report(p + "scale_error_from_10s", worst, "fraction", 0.02, false);
  met = hm::bench::report(p + "scale_jump_followed_in", after_jump_ok ? followed : 1e9, "s", 3.0,
                          false) &&
        met;
  met = hm::bench::report(p + "scale_update_ms_median", update_ms[update_ms.size() / 2], "ms", 1.0,
                          false) &&
        met;
  hm::bench::info(p + "pings_used", pings > 0 ? used / pings : 0.0, "fraction");
  const hm::common::TrajectoryError m = hm::common::absoluteTrajectoryError(metric, truth, true);
  met = hm::bench::report(p + "metric_ate_over_distance",
                          m.path_length > 0 ? m.rmse / m.path_length : 1.0, "fraction", 0.03,
                          false) &&
        met;
  // The odometry (without the jump) with the true scale of its first 10 s, once.
  const double once = trueScale(vo, truth, start + 8.0, jump_time, jump);
  hm::common::Trajectory fixed;
  for (const auto& [stamp, f] : vo) {
    if (!f.has_pose) continue;
    Eigen::Isometry3d t = f.world_T_camera;
    t.translation() *= once;  // without the jump: at best
    fixed.push_back(hm::common::StampedPose::fromTransform(stamp, t));
  }
  const hm::common::TrajectoryError o = hm::common::absoluteTrajectoryError(fixed, truth, true);
  hm::bench::info(p + "scale_once_ate_over_distance",
                  o.path_length > 0 ? o.rmse / o.path_length : 1.0, "fraction");
  return met;
}

bool runStretch(const std::string& label, const hm::sim::SurveyConfig& config) {
  const std::string p = "fusion." + label + ".";
  const hm::sim::AuvRecording rec(config);
  hm::fusion::MonoOdometry vo(rec.cameraModel());
  std::vector<double> ms;
  std::vector<std::pair<double, hm::fusion::MonoFrame>> frames;
  hm::common::Trajectory estimate, truth;
  size_t tracked = 0, maps = 0;
  for (const auto& [stamp, image] : rec.images) {
    const hm::frames::GrayImage g = hm::sim::AuvRecording::gray(image);
    const double t0 = hm::bench::threadSeconds();
    const hm::fusion::MonoFrame f = vo.track(g, stamp);
    ms.push_back(1e3 * (hm::bench::threadSeconds() - t0));
    frames.emplace_back(stamp, f);
    maps += f.new_map;
    if (!f.has_pose) continue;
    ++tracked;
    // Only the last map's poses are one trajectory.
    if (f.new_map) estimate = hm::common::Trajectory();
    estimate.push_back(hm::common::StampedPose::fromTransform(stamp, f.world_T_camera));
  }
  for (const auto& [stamp, image] : rec.images) {
    if (const auto c = rec.hullTCamera(stamp)) {
      truth.push_back(hm::common::StampedPose::fromTransform(stamp, *c));
    }
  }
  std::printf("%s: %zu images, %zu tracked, %zu maps\n", label.c_str(), rec.images.size(), tracked,
              maps);
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted.empty() ? 0.0 : sorted[sorted.size() / 2];
  bool met = hm::bench::report(p + "ms_per_image_median", median, "ms", 33.0, false);
  hm::bench::info(p + "ms_per_image_p95", sorted.empty() ? 0.0 : sorted[sorted.size() * 95 / 100],
                  "ms");
  hm::bench::info(p + "tracked_share",
                  rec.images.empty() ? 0.0 : double(tracked) / rec.images.size(), "fraction");
  // Over the stretch, one trajectory: no new map.
  met = hm::bench::report(p + "maps", static_cast<double>(maps), "maps", 1.0, false) && met;
  const hm::common::TrajectoryError e =
      hm::common::absoluteTrajectoryError(estimate, truth, true, true);
  const double share = e.path_length > 0 ? e.rmse / e.path_length : 1.0;
  met = hm::bench::report(p + "ate_over_distance_sim3", share, "fraction", 0.01, false) && met;
  hm::bench::info(p + "distance", e.path_length, "m");
  hm::bench::info(p + "ate_sim3", e.rmse, "m");
  return scaleChain(p, rec, frames, truth) && met;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 60.0;
  hm::sim::SurveyConfig c;
  c.world = "hull";
  c.duration = seconds;
  c.seed = 1;
  bool met = runStretch("hull_seed1", c);
  c.seed = 2;
  c.skip = 240.0;
  met = runStretch("hull_pass2_seed2", c) && met;
  return met ? 0 : 1;
}
