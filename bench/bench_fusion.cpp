// Monocular visual odometry (MonoOdometry) on the simulated AUV's camera, and
// the sonar's scale for it.
//   targets: 640 x 480 mono at 30 frames per second on one core (the median
//            time per image, in the thread's CPU time, under 33 ms); over 60 s
//            of the hull survey, the trajectory error after a similarity
//            alignment below 1 % of the distance travelled.
// The odometry runs over the camera's images of two stretches of the hull
// mission (seeds 1 and 2; the second from 240 s on, on the second pass), at
// the simulator's camera rate.
// Usage: bench_fusion [SECONDS]  (length of each stretch, default 60)

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_support.h"

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/sim/auv_recording.h"

namespace hm = hull_modelling;

namespace {

bool runStretch(const std::string& label, const hm::sim::SurveyConfig& config) {
  const std::string p = "fusion." + label + ".";
  const hm::sim::AuvRecording rec(config);
  hm::fusion::MonoOdometry vo(rec.cameraModel());
  std::vector<double> ms;
  hm::common::Trajectory estimate, truth;
  size_t tracked = 0, maps = 0;
  for (const auto& [stamp, image] : rec.images) {
    const hm::frames::GrayImage g = hm::sim::AuvRecording::gray(image);
    const double t0 = hm::bench::threadSeconds();
    const hm::fusion::MonoFrame f = vo.track(g, stamp);
    ms.push_back(1e3 * (hm::bench::threadSeconds() - t0));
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
  return met;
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
