// mono_odometry and sonar_camera_scale as launched, on a simulated AUV survey:
// the scale matches the odometry's true scale, the scaled odometry the true
// camera (rigid alignment only); pings before the camera info or the transform
// and malformed pings are counted, and pings without returns keep the last
// estimate, marked stale.

#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <hull_modelling/ProjectedSonarImage.h>
#include <hull_modelling/ScaleEstimate.h>

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/ros/scale_parameters.h"
#include "hull_modelling/ros/sonar_parameters.h"
#include "hull_modelling/ros/survey_writer.h"
#include "hull_modelling/sim/auv_recording.h"
#include "ros_test_support.h"

using namespace hull_modelling;

namespace {

using Values = test::DiagnosticValues;

class SonarCameraScaleNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    nh_ = new ros::NodeHandle;
    sim::SurveyConfig c;
    c.world = "hull";
    c.duration = 20.0;
    c.seed = 6;
    rec_ = new sim::AuvRecording(c);
    images_ = new ros::Publisher(nh_->advertise<sensor_msgs::Image>("/auv/camera/image_raw", 10));
    info_ = new ros::Publisher(
        nh_->advertise<sensor_msgs::CameraInfo>("/auv/camera/camera_info", 1, true));
    pings_ = new ros::Publisher(
        nh_->advertise<hull_modelling::ProjectedSonarImage>("/auv/sonar/image", 10));
    static_tf_ = new tf2_ros::StaticTransformBroadcaster;
    subs_ = new std::vector<ros::Subscriber>{
        nh_->subscribe<nav_msgs::Odometry>("/mono_odometry/odom", 200, &onVisual),
        nh_->subscribe<nav_msgs::Odometry>("/sonar_camera_scale/scaled_odom", 200, &onMetric),
        nh_->subscribe<hull_modelling::ScaleEstimate>("/sonar_camera_scale/scale", 500, &onScale)};
    diagnostics_ = new test::DiagnosticsCollector(*nh_, {"sonar_camera_scale", "mono_odometry"});
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    ASSERT_TRUE(test::waitFor(
        [] { return images_->getNumSubscribers() > 0 && pings_->getNumSubscribers() > 0; }, 30.0));
    ASSERT_TRUE(test::waitFor([] { return !values("sonar_camera_scale").empty(); }, 20.0));
  }
  static void TearDownTestSuite() { spinner_->stop(); }

  static void onVisual(const nav_msgs::Odometry::ConstPtr& m) {
    const std::lock_guard<std::mutex> lock(mutex_);
    visual_.push_back(*m);
  }
  static void onMetric(const nav_msgs::Odometry::ConstPtr& m) {
    const std::lock_guard<std::mutex> lock(mutex_);
    metric_.push_back(*m);
  }
  static void onScale(const hull_modelling::ScaleEstimate::ConstPtr& m) {
    const std::lock_guard<std::mutex> lock(mutex_);
    scales_.push_back(*m);
  }
  static Values values(const std::string& node) { return diagnostics_->latest(node); }

  static hull_modelling::ProjectedSonarImage pingMsg(size_t k) {
    return conversions::sonarPingMsg("auv", rec_->pings[k].first, rec_->pings[k].second);
  }
  // Publishes a ping and waits until the scale node has counted it.
  static Values publishPing(const hull_modelling::ProjectedSonarImage& msg) {
    const size_t before = values("sonar_camera_scale").count("received");
    pings_->publish(msg);
    Values v;
    EXPECT_TRUE(test::waitFor(
        [&] {
          v = values("sonar_camera_scale");
          return v.count("received") > before;
        },
        20.0));
    return v;
  }
  // Publishes an image and waits until the odometry has handled it and the
  // scale node has taken the frame it gave, if any.
  static void publishImage(size_t k) {
    const size_t before = values("mono_odometry").count("tracked_frames");
    images_->publish(
        conversions::cameraImageMsg("auv", rec_->images[k].first, rec_->images[k].second));
    EXPECT_TRUE(test::waitFor(
        [&] {
          const Values m = values("mono_odometry"), s = values("sonar_camera_scale");
          return m.count("tracked_frames") > before && s.count("frames") == m.count("poses");
        },
        20.0))
        << "image " << k;
  }
  static void sendTransforms() {
    const sim::SurveyConfig& c = rec_->config();
    const auto stamped = [](const std::string& child, const Eigen::Isometry3d& t) {
      geometry_msgs::TransformStamped m = tf2::eigenToTransform(t);
      m.header.frame_id = "auv/sonar_tilt";
      m.child_frame_id = child;
      return m;
    };
    static_tf_->sendTransform(std::vector<geometry_msgs::TransformStamped>{
        stamped("auv/sonar", c.tiltTSonar()), stamped("auv/camera_optical", c.tiltTCamera())});
  }

  static ros::NodeHandle* nh_;
  static sim::AuvRecording* rec_;
  static ros::Publisher *images_, *info_, *pings_;
  static tf2_ros::StaticTransformBroadcaster* static_tf_;
  static std::vector<ros::Subscriber>* subs_;
  static ros::AsyncSpinner* spinner_;
  static std::mutex mutex_;
  static test::DiagnosticsCollector* diagnostics_;
  static std::vector<nav_msgs::Odometry> visual_, metric_;
  static std::vector<hull_modelling::ScaleEstimate> scales_;
};

ros::NodeHandle* SonarCameraScaleNode::nh_ = nullptr;
sim::AuvRecording* SonarCameraScaleNode::rec_ = nullptr;
ros::Publisher* SonarCameraScaleNode::images_ = nullptr;
ros::Publisher* SonarCameraScaleNode::info_ = nullptr;
ros::Publisher* SonarCameraScaleNode::pings_ = nullptr;
tf2_ros::StaticTransformBroadcaster* SonarCameraScaleNode::static_tf_ = nullptr;
std::vector<ros::Subscriber>* SonarCameraScaleNode::subs_ = nullptr;
ros::AsyncSpinner* SonarCameraScaleNode::spinner_ = nullptr;
std::mutex SonarCameraScaleNode::mutex_;
test::DiagnosticsCollector* SonarCameraScaleNode::diagnostics_ = nullptr;
std::vector<nav_msgs::Odometry> SonarCameraScaleNode::visual_, SonarCameraScaleNode::metric_;
std::vector<hull_modelling::ScaleEstimate> SonarCameraScaleNode::scales_;

}  // namespace

// config/sonar_camera_scale.yaml, loaded by the launch file, gives every core
// parameter at the core's default: the scale's and the detector's (the map's
// are sonar_mapper's alone).
TEST_F(SonarCameraScaleNode, TheConfigFileGivesEveryCoreParameterItsDefault) {
  fusion::SonarCameraScaleConfig defaults;
  double aperture_deg = defaults.vertical_aperture * 180.0 / M_PI;
  test::expectParametersAtDefaults("/sonar_camera_scale",
                                   conversions::scaleParameters(&defaults, &aperture_deg));
  sonar::SonarMapperConfig mapper;
  mapper.detector = defaults.detector;
  std::string cfar = sonar::cfarKindName(mapper.detector.cfar.kind);
  std::vector<conversions::CoreParameter> detector;
  for (const conversions::CoreParameter& p : conversions::sonarParameters(&mapper, &cfar)) {
    if (p.name.rfind("map_", 0) != 0 && p.name.rfind("cloud_", 0) != 0) {
      detector.push_back(p);
    }
  }
  ASSERT_GE(detector.size(), 12u);
  test::expectParametersAtDefaults("/sonar_camera_scale", detector);
}

// Runs first: a ping before the camera info, then before the transform, then a
// malformed one, each skipped and counted.
TEST_F(SonarCameraScaleNode, PingsWithoutCameraTransformOrShapeAreCounted) {
  Values v = publishPing(pingMsg(0));
  EXPECT_EQ(v.count("skipped_no_camera"), 1u);
  sensor_msgs::CameraInfo info = conversions::cameraInfo(rec_->config().auv_camera);
  info.header.frame_id = "auv/camera_optical";
  info_->publish(info);
  ros::WallDuration(0.3).sleep();
  v = publishPing(pingMsg(0));
  EXPECT_EQ(v.count("skipped_no_tf"), 1u);
  hull_modelling::ProjectedSonarImage bad = pingMsg(0);
  bad.image.data.resize(bad.image.data.size() / 2);
  v = publishPing(bad);
  EXPECT_EQ(v.count("skipped_malformed"), 1u);
  EXPECT_EQ(v.count("pings_used"), 0u);
}

TEST_F(SonarCameraScaleNode, TheScaledOdometryFollowsTheTrueCamera) {
  sendTransforms();
  ros::WallDuration(0.3).sleep();
  // Images and pings in time order.
  size_t i = 0, p = 0;
  while (i < rec_->images.size() || p < rec_->pings.size()) {
    if (p >= rec_->pings.size() ||
        (i < rec_->images.size() && rec_->images[i].first <= rec_->pings[p].first)) {
      publishImage(i++);
    } else {
      publishPing(pingMsg(p++));
    }
  }
  const Values v = values("sonar_camera_scale");
  EXPECT_GE(v.count("pings_used"), rec_->pings.size() * 3 / 4);
  EXPECT_EQ(v.count("map_id"), 1u);
  const std::lock_guard<std::mutex> lock(mutex_);
  ASSERT_FALSE(scales_.empty());
  // The odometry's true scale: of the similarity that fits it to the true camera.
  common::Trajectory visual, metric, truth;
  for (const nav_msgs::Odometry& o : visual_) {
    Eigen::Isometry3d t;
    tf2::fromMsg(o.pose.pose, t);
    visual.push_back(common::StampedPose::fromTransform(o.header.stamp.toSec(), t));
  }
  for (const nav_msgs::Odometry& o : metric_) {
    EXPECT_EQ(o.header.frame_id, "auv/vo_metric");
    Eigen::Isometry3d t;
    tf2::fromMsg(o.pose.pose, t);
    metric.push_back(common::StampedPose::fromTransform(o.header.stamp.toSec(), t));
  }
  for (const auto& [stamp, image] : rec_->images) {
    if (const auto c = rec_->hullTCamera(stamp)) {
      truth.push_back(common::StampedPose::fromTransform(stamp, *c));
    }
  }
  const common::TrajectoryError sim3 = common::absoluteTrajectoryError(visual, truth, true, true);
  const hull_modelling::ScaleEstimate& last = scales_.back();
  EXPECT_NEAR(last.scale / sim3.scale, 1.0, 0.03)
      << "estimate " << last.scale << ", true " << sim3.scale;
  EXPECT_LE(last.confidence_lower, last.scale);
  EXPECT_GE(last.confidence_upper, last.scale);
  EXPECT_GT(last.matches_used, 0u);
  // The metric poses, aligned without a scale.
  ASSERT_GE(metric.size(), visual.size() / 2);
  const common::TrajectoryError se3 = common::absoluteTrajectoryError(metric, truth, true, false);
  std::printf("scale %.4f (true %.4f, %zu pings used), metric ATE %.3f m over %.2f m\n", last.scale,
              sim3.scale, v.count("pings_used"), se3.rmse, se3.path_length);
  ASSERT_GT(se3.path_length, 1.0);
  EXPECT_LT(se3.rmse / se3.path_length, 0.04) << se3.rmse << " m over " << se3.path_length;
}

TEST_F(SonarCameraScaleNode, PingsWithoutReturnsKeepTheEstimateMarkedStale) {
  size_t before = 0;
  double scale = 0.0;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    ASSERT_FALSE(scales_.empty());
    before = scales_.size();
    scale = scales_.back().scale;
  }
  for (size_t k = 0; k < 3; ++k) {
    hull_modelling::ProjectedSonarImage empty = pingMsg(rec_->pings.size() - 1);
    empty.header.stamp += ros::Duration(0.05 * (k + 1));
    std::fill(empty.image.data.begin(), empty.image.data.end(), 0);
    publishPing(empty);
  }
  ASSERT_TRUE(test::waitFor(
      [&] {
        const std::lock_guard<std::mutex> lock(mutex_);
        return scales_.size() >= before + 3;
      },
      5.0));
  const std::lock_guard<std::mutex> lock(mutex_);
  EXPECT_TRUE(scales_.back().stale);
  EXPECT_DOUBLE_EQ(scales_.back().scale, scale);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_sonar_camera_scale_node");
  return RUN_ALL_TESTS();
}
