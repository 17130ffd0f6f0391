// mono_odometry as launched: the simulated AUV's camera images, one at a time,
// give poses that match the true camera up to scale, features in the optical
// frame at their pixels, a new map announced on ~new_map; bad images and stamps
// are skipped and counted, and a time jump back starts a new map.

#include <cmath>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <std_msgs/UInt32.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/ros/mono_odometry_parameters.h"
#include "hull_modelling/ros/survey_writer.h"
#include "hull_modelling/sim/auv_recording.h"
#include "ros_test_support.h"

using namespace hull_modelling;

namespace {

const std::string kNode = "/mono_odometry";
const std::string kFrame = "auv/camera_optical";

using Status = test::DiagnosticValues;

class MonoOdometryNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    nh_ = new ros::NodeHandle;
    sim::SurveyConfig c;
    c.world = "hull";
    c.duration = 14.0;
    c.seed = 4;
    rec_ = new sim::AuvRecording(c);
    images_ = new ros::Publisher(nh_->advertise<sensor_msgs::Image>("/auv/camera/image_raw", 10));
    info_ = new ros::Publisher(
        nh_->advertise<sensor_msgs::CameraInfo>("/auv/camera/camera_info", 1, true));
    diagnostics_ = new test::DiagnosticsCollector(*nh_, {"mono_odometry"});
    odom_ =
        new ros::Subscriber(nh_->subscribe<nav_msgs::Odometry>(kNode + "/odom", 100, &onOdometry));
    features_ = new test::Latest<sensor_msgs::PointCloud2>(*nh_, kNode + "/features");
    new_map_ = new test::Latest<std_msgs::UInt32>(*nh_, kNode + "/new_map");
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    ASSERT_TRUE(test::waitFor([] { return images_->getNumSubscribers() > 0; }, 30.0));
  }
  static void TearDownTestSuite() { spinner_->stop(); }

  static void onOdometry(const nav_msgs::Odometry::ConstPtr& msg) {
    const std::lock_guard<std::mutex> lock(mutex_);
    odometry_.push_back(*msg);
  }
  static Status status() { return diagnostics_->latest("mono_odometry"); }
  static size_t odometryCount() {
    const std::lock_guard<std::mutex> lock(mutex_);
    return odometry_.size();
  }

  static sensor_msgs::CameraInfo cameraInfo() {
    sensor_msgs::CameraInfo info = conversions::cameraInfo(rec_->config().auv_camera);
    info.header.frame_id = kFrame;
    return info;
  }
  static sensor_msgs::Image image(size_t k, double stamp) {
    return conversions::cameraImageMsg("auv", stamp, rec_->images[k].second);
  }
  // Publishes an image and waits until the node has counted it (handled or
  // skipped); the status after.
  static Status publish(const sensor_msgs::Image& msg) {
    const size_t before = status().count("received");
    images_->publish(msg);
    Status s;
    EXPECT_TRUE(test::waitFor(
        [&] {
          s = status();
          return s.count("received") > before && s.count("received") == handled(s);
        },
        20.0))
        << "image " << msg.header.stamp.toSec() << " not handled";
    return s;
  }
  static size_t handled(const Status& s) {
    return s.count("tracked_frames") + s.count("skipped_no_camera") + s.count("skipped_malformed") +
           s.count("skipped_stamp");
  }

  static ros::NodeHandle* nh_;
  static sim::AuvRecording* rec_;
  static ros::Publisher *images_, *info_;
  static test::DiagnosticsCollector* diagnostics_;
  static ros::Subscriber* odom_;
  static test::Latest<sensor_msgs::PointCloud2>* features_;
  static test::Latest<std_msgs::UInt32>* new_map_;
  static ros::AsyncSpinner* spinner_;
  static std::mutex mutex_;
  static std::vector<nav_msgs::Odometry> odometry_;
};

ros::NodeHandle* MonoOdometryNode::nh_ = nullptr;
sim::AuvRecording* MonoOdometryNode::rec_ = nullptr;
ros::Publisher* MonoOdometryNode::images_ = nullptr;
ros::Publisher* MonoOdometryNode::info_ = nullptr;
test::DiagnosticsCollector* MonoOdometryNode::diagnostics_ = nullptr;
ros::Subscriber* MonoOdometryNode::odom_ = nullptr;
test::Latest<sensor_msgs::PointCloud2>* MonoOdometryNode::features_ = nullptr;
test::Latest<std_msgs::UInt32>* MonoOdometryNode::new_map_ = nullptr;
ros::AsyncSpinner* MonoOdometryNode::spinner_ = nullptr;
std::mutex MonoOdometryNode::mutex_;
std::vector<nav_msgs::Odometry> MonoOdometryNode::odometry_;

}  // namespace

// Runs first: without a CameraInfo an image is skipped and counted.
TEST_F(MonoOdometryNode, AnImageBeforeTheCameraInfoIsSkipped) {
  ASSERT_TRUE(test::waitFor([] { return status().values.count("received") > 0; }, 20.0));
  const Status s = publish(image(0, rec_->images[0].first));
  EXPECT_EQ(s.count("skipped_no_camera"), 1u);
  EXPECT_EQ(s.count("tracked_frames"), 0u);
}

// config/mono_odometry.yaml, loaded by the launch file, gives every core
// parameter, at the core's default.
TEST_F(MonoOdometryNode, TheConfigFileGivesEveryCoreParameterItsDefault) {
  fusion::MonoOdometryConfig defaults;
  const std::vector<conversions::CoreParameter> params =
      conversions::monoOdometryParameters(&defaults);
  ASSERT_GE(params.size(), 20u);
  test::expectParametersAtDefaults(kNode, params);
}

TEST_F(MonoOdometryNode, TracksTheSurveyUpToScaleWithFeaturesAtTheirPixels) {
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  info_->publish(cameraInfo());
  ros::WallDuration(0.5).sleep();
  for (size_t k = 0; k < rec_->images.size(); ++k) publish(image(k, rec_->images[k].first));
  const Status s = status();
  EXPECT_EQ(s.count("tracked_frames"), rec_->images.size());
  // One map, announced.
  const std_msgs::UInt32 id = new_map_->waitUntil([](const std_msgs::UInt32&) { return true; });
  EXPECT_EQ(id.data, 1u);
  EXPECT_EQ(s.count("map_id"), 1u);
  // The poses against the true camera, aligned with a scale: the survey's images
  // after the initialisation, within 2 % of the distance travelled.
  common::Trajectory estimate, truth;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (const nav_msgs::Odometry& o : odometry_) {
      EXPECT_EQ(o.header.frame_id, "auv/vo_odom");
      EXPECT_EQ(o.child_frame_id, kFrame);
      Eigen::Isometry3d t;
      tf2::fromMsg(o.pose.pose, t);
      estimate.push_back(common::StampedPose::fromTransform(o.header.stamp.toSec(), t));
    }
  }
  EXPECT_GE(estimate.size(), rec_->images.size() * 3 / 4);
  for (const auto& [stamp, img] : rec_->images) {
    if (const auto c = rec_->hullTCamera(stamp)) {
      truth.push_back(common::StampedPose::fromTransform(stamp, *c));
    }
  }
  const common::TrajectoryError e = common::absoluteTrajectoryError(estimate, truth, true, true);
  ASSERT_GT(e.path_length, 1.0);
  EXPECT_LT(e.rmse / e.path_length, 0.02) << e.rmse << " m over " << e.path_length << " m";
  // The tf, when asked: vo_odom -> the camera, as the last pose.
  ASSERT_TRUE(buffer.canTransform("auv/vo_odom", kFrame, ros::Time(0), ros::Duration(2.0)));
  Eigen::Isometry3d last_pose;
  tf2::fromMsg(odometry_.back().pose.pose, last_pose);
  const Eigen::Isometry3d on_tf =
      tf2::transformToEigen(buffer.lookupTransform("auv/vo_odom", kFrame, ros::Time(0)));
  EXPECT_LT((on_tf.translation() - last_pose.translation()).norm(), 1e-6);
  // The features of the last image: in front of the camera, at their pixels.
  const sensor_msgs::PointCloud2 cloud = features_->latest();
  ASSERT_GT(cloud.width * cloud.height, 20u);
  EXPECT_EQ(cloud.header.frame_id, kFrame);
  std::vector<std::string> names;
  for (const sensor_msgs::PointField& f : cloud.fields) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "u", "v"}));
  const frames::CameraModel m = rec_->cameraModel();
  size_t at_pixel = 0, n = 0;
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), u(cloud, "u");
  for (; x != x.end(); ++x, ++u, ++n) {
    EXPECT_GT(x[2], 0.0f);
    EXPECT_GE(u[0], 0.0f);
    EXPECT_LT(u[0], m.width);
    EXPECT_GE(u[1], 0.0f);
    EXPECT_LT(u[1], m.height);
    const double pu = m.fx * x[0] / x[2] + m.cx, pv = m.fy * x[1] / x[2] + m.cy;
    at_pixel += std::hypot(pu - u[0], pv - u[1]) <= 3.0;
  }
  EXPECT_GE(at_pixel, 0.9 * n);
}

TEST_F(MonoOdometryNode, BadImagesAndStampsAreSkippedAndATimeJumpStartsANewMap) {
  const Status before = status();
  const double last = rec_->images.back().first;
  sensor_msgs::Image wrong_size = image(0, last + 0.1);
  wrong_size.width /= 2;
  wrong_size.step /= 2;
  wrong_size.data.resize(wrong_size.step * wrong_size.height);
  sensor_msgs::Image unknown = image(0, last + 0.2);
  unknown.encoding = "no_such_encoding";
  sensor_msgs::Image truncated = image(0, last + 0.3);
  truncated.data.resize(truncated.data.size() / 3);
  publish(wrong_size);
  publish(unknown);
  Status s = publish(truncated);
  EXPECT_EQ(s.count("skipped_malformed"), before.count("skipped_malformed") + 3);
  // The same stamp again, and one a little back: skipped, the map kept.
  publish(image(rec_->images.size() - 1, last));
  s = publish(image(rec_->images.size() - 2, last - 0.3));
  EXPECT_EQ(s.count("skipped_stamp"), before.count("skipped_stamp") + 2);
  EXPECT_EQ(s.count("time_jump_restarts"), 0u);
  EXPECT_EQ(s.count("map_id"), 1u);
  // Back to the start (a bag that loops): a new map, announced with id 2.
  for (size_t k = 0; k < 20; ++k) s = publish(image(k, rec_->images[k].first));
  EXPECT_EQ(s.count("time_jump_restarts"), 1u);
  const std_msgs::UInt32 id =
      new_map_->waitUntil([](const std_msgs::UInt32& m) { return m.data == 2u; });
  EXPECT_EQ(id.data, 2u);
  EXPECT_EQ(s.count("map_id"), 2u);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_mono_odometry_node");
  return RUN_ALL_TESTS();
}
