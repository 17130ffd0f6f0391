#pragma once

// What the TSDF benches keep of a simulated survey: the LiDAR sweeps (points,
// times and intensities only) and the true base_link poses.

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/trajectory.h"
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

/// A simulated MAV survey of the hull (no camera images), run and recorded,
/// with the true sensor pose in `hull` at any time of it.
struct RecordedHullSurvey {
  explicit RecordedHullSurvey(double duration) : config(makeConfig(duration)), simulator(config) {
    simulator.run(rec);
    hull_T_sensor = tsdf::trajectoryPoseFunction(rec.truth, config.mav_T_lidar, 0.05);
    std::printf("%zu sweeps of %ux%u over %.1f s\n", rec.sweeps.size(),
                rec.sweeps.empty() ? 0u : rec.sweeps[0].height,
                rec.sweeps.empty() ? 0u : rec.sweeps[0].width, duration);
  }

  static sim::SurveyConfig makeConfig(double duration) {
    sim::SurveyConfig c;
    c.world = "hull";
    c.scenario = "mav";
    c.duration = duration;
    c.mav_camera_rate = 0.0;
    return c;
  }

  sim::SurveyConfig config;
  sim::SurveySimulator simulator;
  SurveyRecorder rec;
  tsdf::SensorPoseFunction hull_T_sensor;
};

}  // namespace bench
}  // namespace hull_modelling
