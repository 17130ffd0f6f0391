#pragma once

// What the TSDF benches keep of a simulated survey: the LiDAR sweeps (points,
// times and intensities only) and the true base_link poses.

#include <string>
#include <utility>
#include <vector>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/sim/survey.h"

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

}  // namespace bench
}  // namespace hull_modelling
