#pragma once

// Runs the odometry on a simulated survey's sweeps as they come and keeps the
// true base_link trajectory in `hull` and in `earth`.

#include <string>

#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/sim/survey.h"

namespace hull_modelling {
namespace test {

struct OdometryFlight : sim::SurveySink {
  OdometryFlight(odometry::LidarOdometry* odometry, const sim::SurveySimulator& simulator,
                 const sim::VesselMotionConfig& vessel_motion)
      : odom(odometry), world(&simulator.world()), motion(&vessel_motion) {}

  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    tracked += odom->process(sweep).status == odometry::OdometryResult::Status::kTracking;
  }
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double stamp, const Eigen::Isometry3d& p) override {
    hull.push_back(common::StampedPose::fromTransform(stamp, p));
    earth.push_back(
        common::StampedPose::fromTransform(stamp, sim::earthTHull(*world, *motion, stamp) * p));
  }

  odometry::LidarOdometry* odom;
  const sim::World* world;
  const sim::VesselMotionConfig* motion;
  common::Trajectory hull, earth;  ///< true base_link poses
  size_t tracked = 0;              ///< sweeps the odometry tracked
};

}  // namespace test
}  // namespace hull_modelling
