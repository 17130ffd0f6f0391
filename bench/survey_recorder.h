#pragma once

// What the TSDF benches keep of a simulated survey: the LiDAR sweeps (points,
// times and intensities only) and the true base_link poses; and the surface of
// the structure that the LiDAR saw, to measure a model's completeness against.

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "bench_support.h"

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/mesh/completeness.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/tsdf/deskew.h"

namespace hull_modelling {
namespace bench {

/// The sweep's geometry, times and intensities (the other attributes dropped).
inline common::PointCloud lidarPart(const common::PointCloud& sweep) {
  common::PointCloud s;
  s.stamp = sweep.stamp;
  s.frame_id = sweep.frame_id;
  s.width = sweep.width;
  s.height = sweep.height;
  s.points = sweep.points;
  s.time = sweep.time;
  s.intensity = sweep.intensity;
  return s;
}

class SurveyRecorder : public sim::SurveySink {
 public:
  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    sweeps.push_back(lidarPart(sweep));
  }
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double stamp, const Eigen::Isometry3d& p) override {
    truth.push_back(common::StampedPose::fromTransform(stamp, p));
  }
  std::vector<common::PointCloud> sweeps;
  common::Trajectory truth;
};

/// A simulated MAV survey (no camera images), run and recorded, with the true
/// sensor pose in `hull` at any time of it.
struct RecordedSurvey {
  explicit RecordedSurvey(const sim::SurveyConfig& c) : config(c), simulator(config) {
    simulator.run(rec);
    hull_T_sensor = tsdf::trajectoryPoseFunction(rec.truth, config.mav_T_lidar, 0.05);
    std::printf("%s: %zu sweeps of %ux%u over %.1f s, standoff %.1f m, seed %u\n",
                config.world.c_str(), rec.sweeps.size(),
                rec.sweeps.empty() ? 0u : rec.sweeps[0].height,
                rec.sweeps.empty() ? 0u : rec.sweeps[0].width, config.duration,
                config.mission.standoff, config.seed);
  }

  /// The MAV's survey of a world ("hull" or "tank"), no camera images.
  static sim::SurveyConfig makeConfig(const std::string& world, double duration,
                                      double standoff = sim::MissionConfig().standoff,
                                      uint32_t seed = 1) {
    sim::SurveyConfig c;
    c.world = world;
    c.scenario = "mav";
    c.duration = duration;
    c.seed = seed;
    c.mission.standoff = standoff;
    c.mav_camera_rate = 0.0;
    return c;
  }

  sim::SurveyConfig config;
  sim::SurveySimulator simulator;
  SurveyRecorder rec;
  tsdf::SensorPoseFunction hull_T_sensor;
};

/// The default MAV survey of the hull.
struct RecordedHullSurvey : RecordedSurvey {
  explicit RecordedHullSurvey(double duration) : RecordedSurvey(makeConfig("hull", duration)) {}
};

/// Marks what the sweep's returns within [min_range, max_range] saw, placed by
/// world_T_sensor(t) in the frame of `seen`.
inline void addSweepToSeenSurface(const common::PointCloud& sweep,
                                  const tsdf::SensorPoseFunction& world_T_sensor, float min_range,
                                  float max_range, mesh::SeenSurface* seen) {
  for (const tsdf::WorldReturn& r :
       tsdf::sweepInWorld(sweep, world_T_sensor, min_range, max_range)) {
    seen->add(r.point, r.range);
  }
}

/// The distance bands (m) the completeness is reported in, and its targets: the
/// share of the seen surface within a voxel of the mesh, 0.99 in every band up
/// to 30 m, 0.94 beyond (a band the survey saw nothing of is not reported).
inline const std::vector<float>& completenessBands() {
  static const std::vector<float> edges = {0.0f, 10.0f, 20.0f, 30.0f, 50.0f};
  return edges;
}

/// Reports the completeness of `model` against the seen surface, per band and in
/// all (names `<prefix>completeness_<from>_<to>m` and `<prefix>completeness`);
/// with `band_targets`, the band targets above, and `overall_target` for all (0:
/// none). Returns whether the targets were met.
inline bool reportCompleteness(
    const std::string& prefix, const std::vector<mesh::SurfaceSample>& seen,
    const common::TriangleMesh& model, float tolerance, bool band_targets, double overall_target,
    const Eigen::Isometry3d& hull_T_model = Eigen::Isometry3d::Identity()) {
  const std::vector<mesh::RangeBand> bands =
      mesh::completenessByRange(seen, model, tolerance, completenessBands(), hull_T_model);
  bool met = true;
  for (const mesh::RangeBand& b : bands) {
    char name[96];
    if (std::isfinite(b.max_range)) {
      std::snprintf(name, sizeof name, "%scompleteness_%.0f_%.0fm", prefix.c_str(), b.min_range,
                    b.max_range);
    } else {
      std::snprintf(name, sizeof name, "%scompleteness", prefix.c_str());
    }
    info(std::string(name) + ".samples", static_cast<double>(b.seen), "samples");
    if (b.seen == 0) continue;  // the survey saw nothing from this far
    const double target = !std::isfinite(b.max_range) ? overall_target
                          : !band_targets             ? 0.0
                          : b.max_range <= 30.0f      ? 0.99
                                                      : 0.94;
    if (target > 0.0) {
      met = report(name, b.fraction(), "fraction", target, true) && met;
    } else {
      info(name, b.fraction(), "fraction");
    }
  }
  return met;
}

}  // namespace bench
}  // namespace hull_modelling
