// Monocular visual odometry (MonoOdometry) on the simulated AUV's camera, and
// the sonar's scale for it (SonarCameraScale), over three 60 s stretches: of
// the hull mission (seed 1 from the start; seed 2 from 240 s on, the second
// pass) and of the tank's at a 1.5 m standoff (seed 3), at the simulator's
// camera rate (5 Hz) and ping rate (10 Hz).
// Odometry targets: 640 x 480 mono at 30 frames per second on one core (the
//   median time per image, in the thread's CPU time, under 33 ms); one map
//   throughout; the trajectory error after a similarity alignment below 1 % of
//   the distance travelled.
// Scale, with 20 % of the acoustic returns made outliers (a range anywhere
// from 0.3 to 5 m) and the odometry's scale made to jump by 25 % halfway:
//   targets: the estimate within 2 % of the true scale from 10 s on but for
//   the 3 s after the jump, and within 2 % of it in 3 s after the jump; the
//   metric trajectory, rigidly aligned (no scale fitted), within 3 % of the
//   distance; the scale update (matching and estimate, the sonar's detection
//   apart) under 1 ms per ping. The true scale at a time is the structure's: the
//   median over the last second's frames of each frame's median ratio of true
//   to visual distance of its tracked points (what the sonar measures). The
//   motion's scale (a similarity fit of the last 5 s or more of the trajectory)
//   is reported beside it; it is ill-conditioned while the vehicle hovers. A
//   step of the odometry's own scale (the true scale moving more than 2 % in
//   1 s) has the jump's 3 s to be followed, and is counted.
//   Beside them, the odometry without the jump and with the motion's scale of
//   its first 10 s applied throughout (what a single-beam echosounder would
//   give at best).
// Usage: bench_fusion [SECONDS [CASE]]  (length of each stretch, default 60;
// CASE: only the stretches whose label contains it)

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
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/sonar_ping.h"

namespace hm = hull_modelling;

namespace {

// The motion's scale at t: that of the similarity aligning the odometry's camera
// positions of the last 5 s up to t to the true ones (the span the estimate's
// window sees), or of as many more seconds, up to 15, as the camera needs to
// have moved 1 m; on t's side of the jump. 0 when it moved less.
double motionScale(const std::vector<std::pair<double, hm::fusion::MonoFrame>>& frames,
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

// The odometry's structure scale in each frame: the median over its tracked
// features of the true distance along the feature's pixel ray (cast from the
// true camera onto the structure) over the odometry's distance to the point.
// This is what the sonar's matches measure. 0 for a frame with under 10.
std::vector<double> structureScales(
    const std::vector<std::pair<double, hm::fusion::MonoFrame>>& frames,
    const hm::sim::AuvRecording& rec) {
  const hm::sim::World world = hm::sim::makeWorld(rec.config());
  hm::sim::RayCaster caster(world);
  // Rays in `hull`: the structure at the origin of `earth`.
  caster.setState(Eigen::Isometry3d::Identity(), world.water_level);
  const hm::frames::CameraModel cam = rec.cameraModel();
  std::vector<double> scales(frames.size(), 0.0);
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& [stamp, f] = frames[i];
    const auto hull_T_camera = rec.hullTCamera(stamp);
    if (!f.has_pose || !hull_T_camera) continue;
    std::vector<double> ratios;
    for (const hm::fusion::TrackedFeature& t : f.features) {
      const double vo = t.point.norm();
      if (!(vo > 0)) continue;
      const Eigen::Vector3d ray((t.pixel.x() - cam.cx) / cam.fx, (t.pixel.y() - cam.cy) / cam.fy,
                                1.0);
      const hm::sim::RayHit hit = caster.cast(hull_T_camera->translation(),
                                              hull_T_camera->linear() * ray.normalized(), 0.05, 50);
      if (hit.hit && hit.on_structure) ratios.push_back(hit.distance / vo);
    }
    if (ratios.size() < 10) continue;
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    scales[i] = ratios[ratios.size() / 2];
  }
  return scales;
}

// The median of the frames' structure scales over the `span` seconds up to t,
// on t's side of the jump (times the jump after it); 0 without any.
double structureScale(const std::vector<std::pair<double, hm::fusion::MonoFrame>>& frames,
                      const std::vector<double>& scales, double t, double span, double jump_time,
                      double jump) {
  std::vector<double> in;
  for (size_t i = 0; i < frames.size(); ++i) {
    const double stamp = frames[i].first;
    if (stamp > t || t - stamp > span || (stamp < jump_time) != (t < jump_time)) continue;
    if (scales[i] > 0) in.push_back(scales[i]);
  }
  if (in.empty()) return 0.0;
  std::nth_element(in.begin(), in.begin() + in.size() / 2, in.end());
  return in[in.size() / 2] * (t >= jump_time ? jump : 1.0);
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
  double worst = 0.0, worst_motion = 0.0, followed = -1.0;
  // Steps of the odometry's own scale (more than 2 % within 1 s): each has the
  // same 3 s to be followed as the jump.
  std::vector<std::pair<double, double>> history;  // stamp, true scale
  double step = -1e9, step_followed = 0.0, worst_step = 0.0;
  size_t steps = 0;
  const std::vector<double> structure = structureScales(vo, rec);
  hm::common::Trajectory metric;
  double used = 0, pings = 0;
  uint32_t restarts = 0;
  for (const auto& [stamp, sim_ping] : rec.pings) {
    for (; next_frame < vo.size() && vo[next_frame].first <= stamp; ++next_frame) {
      hm::fusion::MonoFrame f = vo[next_frame].second;
      if (vo[next_frame].first >= jump_time) {
        f.world_T_camera.translation() /= jump;
        for (hm::fusion::TrackedFeature& t : f.features) t.point /= jump;
      }
      fusion.addFrame(vo[next_frame].first, f);
      // Only the last map's poses are one trajectory.
      if (f.new_map) metric = hm::common::Trajectory();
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
    restarts = up.estimate.resets;
    if (!up.estimate.valid) continue;
    const auto error = [&](double reference) {
      return reference > 0 ? std::abs(up.estimate.scale / reference - 1.0) : 0.0;
    };
    const double reference = structureScale(vo, structure, stamp, 1.0, jump_time, jump);
    const double e = error(reference);
    const double e_motion = error(motionScale(vo, truth, stamp, jump_time, jump));
    double ago = 0.0;
    for (const auto& [t, r] : history) {
      if (t <= stamp - 1.0 && (t < jump_time) == (stamp < jump_time)) ago = r;
    }
    history.emplace_back(stamp, reference);
    if (stamp >= step + 3.0 && ago > 0 && reference > 0 && std::abs(reference / ago - 1) > 0.02) {
      if (steps > 0 && step_followed < 0) worst_step = 1e9;  // the last one never was
      step = stamp;
      ++steps;
      step_followed = -1.0;
    }
    if (steps > 0 && step_followed < 0 && e > 0 && e <= 0.02) {
      step_followed = stamp - step;
      worst_step = std::max(worst_step, step_followed);
    }
    // Judged from 10 s on, but for the 3 s after the jump and after a step.
    if (stamp >= start + 10.0 && (stamp < jump_time || stamp >= jump_time + 3.0) &&
        stamp >= step + 3.0) {
      worst = std::max(worst, e);
      worst_motion = std::max(worst_motion, e_motion);
    }
    // The jump is followed at the first ping after it within 2 % of the truth.
    if (stamp >= jump_time && followed < 0 && e > 0 && e <= 0.02) followed = stamp - jump_time;
  }
  if (steps > 0 && step_followed < 0) worst_step = 1e9;
  std::sort(update_ms.begin(), update_ms.end());
  bool met = hm::bench::report(p + "scale_error_from_10s", worst, "fraction", 0.02, false);
  hm::bench::info(p + "scale_error_vs_motion_from_10s", worst_motion, "fraction");
  met = hm::bench::report(p + "scale_jump_followed_in", followed >= 0 ? followed : 1e9, "s", 3.0,
                          false) &&
        met;
  hm::bench::info(p + "odometry_scale_steps", static_cast<double>(steps), "steps");
  met =
      hm::bench::report(p + "odometry_scale_steps_followed_in", worst_step, "s", 3.0, false) && met;
  met = hm::bench::report(p + "scale_update_ms_median", update_ms[update_ms.size() / 2], "ms", 1.0,
                          false) &&
        met;
  hm::bench::info(p + "pings_used", pings > 0 ? used / pings : 0.0, "fraction");
  hm::bench::info(p + "scale_window_restarts", restarts, "restarts");
  const hm::common::TrajectoryError m = hm::common::absoluteTrajectoryError(metric, truth, true);
  met = hm::bench::report(p + "metric_ate_over_distance",
                          m.path_length > 0 ? m.rmse / m.path_length : 1.0, "fraction", 0.03,
                          false) &&
        met;
  // The odometry (without the jump) with the true scale of its first 10 s, once.
  const double once = motionScale(vo, truth, start + 8.0, jump_time, jump);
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
  const std::string only = argc > 2 ? argv[2] : "";
  hm::sim::SurveyConfig hull;
  hull.world = "hull";
  hull.duration = seconds;
  hull.seed = 1;
  hm::sim::SurveyConfig pass2 = hull;
  pass2.seed = 2;
  pass2.skip = 240.0;
  // The tank, nearer the wall.
  hm::sim::SurveyConfig tank = hull;
  tank.world = "tank";
  tank.seed = 3;
  tank.mission.auv_standoff = 1.5;
  bool met = true, any = false;
  for (const auto& [label, config] : {std::pair{std::string("hull_seed1"), hull},
                                      std::pair{std::string("hull_pass2_seed2"), pass2},
                                      std::pair{std::string("tank_1.5m_seed3"), tank}}) {
    if (label.find(only) == std::string::npos) continue;
    any = true;
    met = runStretch(label, config) && met;
  }
  if (!any) std::fprintf(stderr, "bench_fusion: no case matches '%s'\n", only.c_str());
  return met && any ? 0 : 1;
}
