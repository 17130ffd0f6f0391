// marker_frame and goal_translator, launched by marker_frame.test: synthetic
// views of the reference marker with a known camera pose, the camera's pose in
// mav/odom on tf, and bad input.

#include <atomic>
#include <map>
#include <mutex>
#include <string>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <hull_modelling/MarkerDetectionArray.h>

#include "../unit/frames/frames_test_support.h"

using namespace hull_modelling;

namespace {

// The truth: hull <- mav/odom, and the camera's pose in hull.
Eigen::Isometry3d hullTOdom() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(12.0, -30.0, 1.5);
  return t;
}

const Eigen::Isometry3d& hullTCamera() {
  static const Eigen::Isometry3d t =
      test::lookAt(Eigen::Vector3d(1.2, -1.6, 0.3), Eigen::Vector3d(0.1, 0.0, 0.0));
  return t;
}

class MarkerFrameNodeTest : public ::testing::Test {
 protected:
  MarkerFrameNodeTest() : listener_(buffer_) {
    image_pub_ = nh_.advertise<sensor_msgs::Image>("/mav/camera/image_raw", 5);
    info_pub_ = nh_.advertise<sensor_msgs::CameraInfo>("/mav/camera/camera_info", 5, true);
    goal_pub_ = nh_.advertise<geometry_msgs::PoseStamped>("/hull_goal", 5);
    path_pub_ = nh_.advertise<nav_msgs::Path>("/hull_path", 5);
    detections_sub_ =
        nh_.subscribe("/marker_frame/detections", 10, &MarkerFrameNodeTest::detections, this);
    status_sub_ = nh_.subscribe("/diagnostics", 10, &MarkerFrameNodeTest::status, this);
    goal_sub_ = nh_.subscribe("/mav/goal", 10, &MarkerFrameNodeTest::goal, this);
    path_sub_ = nh_.subscribe("/mav/path", 10, &MarkerFrameNodeTest::path, this);
    camera_ = test::pinhole(640, 480, 500.0);
    frames::MarkerSpec m;
    m.hull_T_tag = frames::referenceTagPose();
    // The second marker of the bundle (marker_frame.test) and one that is not in it.
    const frames::MarkerSpec second{
        "tag36h11", 1, 0.3,
        frames::tagPoseFromXyzRpy(Eigen::Vector3d(0.5, 0.0, -0.6), Eigen::Vector3d::Zero())};
    const frames::MarkerSpec stranger{
        "tag36h11", 7, 0.3,
        frames::tagPoseFromXyzRpy(Eigen::Vector3d(-0.6, 0.0, -0.6), Eigen::Vector3d::Zero())};
    image_ = test::renderMarkers({m, second, stranger}, camera_, hullTCamera(), 1.0, 3, 1);
    for (int i = 0;
         i < 50 && (image_pub_.getNumSubscribers() == 0 || goal_pub_.getNumSubscribers() == 0);
         ++i) {
      ros::Duration(0.1).sleep();
    }
  }

  sensor_msgs::CameraInfo info(uint32_t width = 640) const {
    sensor_msgs::CameraInfo i;
    i.width = width;
    i.height = 480;
    i.distortion_model = "plumb_bob";
    i.D = {0, 0, 0, 0, 0};
    i.K = {camera_.fx, 0, camera_.cx, 0, camera_.fy, camera_.cy, 0, 0, 1};
    return i;
  }

  sensor_msgs::Image imageMsg(const ros::Time& stamp, const std::string& encoding = "mono8") {
    sensor_msgs::Image msg;
    msg.header.stamp = stamp;
    msg.header.frame_id = "mav/camera_optical";
    msg.width = image_.width;
    msg.height = image_.height;
    msg.encoding = encoding;
    msg.step = image_.width;
    msg.data = image_.data;
    return msg;
  }

  // odom <- camera at `stamp` on tf.
  void sendCameraPose(const ros::Time& stamp) {
    geometry_msgs::TransformStamped t =
        tf2::eigenToTransform(hullTOdom().inverse() * hullTCamera());
    t.header.stamp = stamp;
    t.header.frame_id = "mav/odom";
    t.child_frame_id = "mav/camera_optical";
    broadcaster_.sendTransform(t);
  }

  template <typename Predicate>
  bool waitFor(Predicate done, double seconds = 5.0) {
    const ros::WallTime end = ros::WallTime::now() + ros::WallDuration(seconds);
    while (ros::WallTime::now() < end) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (done()) return true;
      }
      ros::Duration(0.02).sleep();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    return done();
  }

  // A /diagnostics counter; call with mutex_ held (inside waitFor).
  size_t counter(const std::string& key) {
    return counters_.count(key) ? std::stoul(counters_[key]) : 0;
  }

  void detections(const MarkerDetectionArray::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    last_detections_ = *msg;
    ++detections_;
  }
  void status(const diagnostic_msgs::DiagnosticArray::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& s : msg->status) {
      if (s.name.find("marker_frame") == std::string::npos) continue;
      for (const auto& kv : s.values) counters_[kv.key] = kv.value;
      status_message_ = s.message;
    }
  }
  void goal(const geometry_msgs::PoseStamped::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    goals_.push_back(*msg);
  }
  void path(const nav_msgs::Path::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    paths_.push_back(*msg);
  }

  ros::NodeHandle nh_;
  tf2_ros::Buffer buffer_;
  tf2_ros::TransformListener listener_;
  tf2_ros::TransformBroadcaster broadcaster_;
  ros::Publisher image_pub_, info_pub_, goal_pub_, path_pub_;
  ros::Subscriber detections_sub_, status_sub_, goal_sub_, path_sub_;
  frames::CameraModel camera_;
  frames::GrayImage image_;
  std::mutex mutex_;
  MarkerDetectionArray last_detections_;
  size_t detections_ = 0;
  std::map<std::string, std::string> counters_;
  std::string status_message_;
  std::vector<geometry_msgs::PoseStamped> goals_;
  std::vector<nav_msgs::Path> paths_;
};

TEST_F(MarkerFrameNodeTest, AlignsBadInputIsCountedAndGoalsTranslate) {
  // Before any alignment a goal in hull is refused, never sent untranslated.
  geometry_msgs::PoseStamped g;
  g.header.frame_id = "hull";
  g.header.stamp = ros::Time::now();
  g.pose.position.x = 5.0;
  g.pose.position.y = -2.0;
  g.pose.position.z = 3.0;
  g.pose.orientation.w = 1.0;
  goal_pub_.publish(g);
  ros::Duration(0.5).sleep();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    EXPECT_TRUE(goals_.empty());
  }

  // An image before camera_info: skipped and counted.
  image_pub_.publish(imageMsg(ros::Time::now()));
  ASSERT_TRUE(waitFor([&] {
    return counters_.count("skipped_no_camera_info") && counters_["skipped_no_camera_info"] != "0";
  }));
  EXPECT_EQ(status_message_, "waiting for a sighting of the bundle");

  // camera_info of another width: the image's size disagrees, skipped.
  info_pub_.publish(info(800));
  ros::Duration(0.3).sleep();
  image_pub_.publish(imageMsg(ros::Time::now()));
  ASSERT_TRUE(waitFor([&] { return counter("skipped_size_mismatch") > 0; }));

  // The right calibration; an unknown encoding, then an image without tf.
  info_pub_.publish(info());
  ros::Duration(0.3).sleep();
  image_pub_.publish(imageMsg(ros::Time::now(), "yuv422"));
  ASSERT_TRUE(waitFor([&] {
    return counters_.count("skipped_malformed") && counters_["skipped_malformed"] != "0";
  }));
  size_t before;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    before = detections_;
  }
  image_pub_.publish(imageMsg(ros::Time::now()));
  ASSERT_TRUE(waitFor([&] { return detections_ > before; }));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // The reference marker and the second of the bundle (from the markers
    // parameter) are used together; the stranger is reported, not used.
    ASSERT_EQ(last_detections_.detections.size(), 3u);
    for (const MarkerDetection& d : last_detections_.detections) {
      EXPECT_EQ(d.in_bundle, d.id == 0 || d.id == 1) << d.id;
    }
    EXPECT_EQ(last_detections_.markers_used, 2);
    EXPECT_TRUE(last_detections_.pose_valid) << last_detections_.reason;
    Eigen::Isometry3d camera;
    tf2::fromMsg(last_detections_.camera_pose, camera);
    EXPECT_LT((camera.translation() - hullTCamera().translation()).norm(), 0.01);
    EXPECT_EQ(last_detections_.alignment, "");  // no tf: not a sighting
  }
  ASSERT_TRUE(waitFor([&] { return counter("poses_without_tf") > 0; }));

  // With the camera's pose in mav/odom: hull -> mav/odom on tf, as the truth.
  for (int i = 0; i < 3; ++i) {
    const ros::Time stamp = ros::Time::now();
    sendCameraPose(stamp);
    ros::Duration(0.05).sleep();
    image_pub_.publish(imageMsg(stamp));
    ros::Duration(0.3).sleep();
  }
  ASSERT_TRUE(waitFor([&] { return counter("sightings_accepted") == 3; }, 5.0));
  std::string error;
  ASSERT_TRUE(buffer_.canTransform("hull", "mav/odom", ros::Time(0), ros::Duration(2.0), &error))
      << error;
  const Eigen::Isometry3d estimate =
      tf2::transformToEigen(buffer_.lookupTransform("hull", "mav/odom", ros::Time(0)));
  // The camera's position in hull through the estimate, as seen from 2 m.
  const Eigen::Isometry3d camera_in_hull = estimate * hullTOdom().inverse() * hullTCamera();
  EXPECT_LT((camera_in_hull.translation() - hullTCamera().translation()).norm(), 0.01);
  // It keeps being published between sightings, stamped now.
  const ros::Time later = ros::Time::now() + ros::Duration(0.5);
  ros::Duration(0.7).sleep();
  EXPECT_GE(buffer_.lookupTransform("hull", "mav/odom", ros::Time(0)).header.stamp, later);
  EXPECT_TRUE(waitFor([&] { return status_message_ == "aligned"; }));

  // Goals and paths in hull come out in mav/odom: the inverse alignment applied.
  goal_pub_.publish(g);
  nav_msgs::Path p;
  p.header = g.header;
  p.poses = {g, g};
  p.poses[1].pose.position.z = 6.0;
  path_pub_.publish(p);
  ASSERT_TRUE(waitFor([&] { return !goals_.empty() && !paths_.empty(); }));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const geometry_msgs::PoseStamped& out = goals_.back();
    EXPECT_EQ(out.header.frame_id, "mav/odom");
    Eigen::Isometry3d in_hull, in_odom;
    tf2::fromMsg(g.pose, in_hull);
    tf2::fromMsg(out.pose, in_odom);
    const Eigen::Isometry3d expected = estimate.inverse() * in_hull;
    EXPECT_LT((in_odom.matrix() - expected.matrix()).norm(), 1e-6);
    ASSERT_EQ(paths_.back().poses.size(), 2u);
    EXPECT_EQ(paths_.back().header.frame_id, "mav/odom");
    tf2::fromMsg(paths_.back().poses[1].pose, in_odom);
    tf2::fromMsg(p.poses[1].pose, in_hull);
    EXPECT_LT((in_odom.matrix() - (estimate.inverse() * in_hull).matrix()).norm(), 1e-6);
  }

  // Another node giving mav/odom a parent: marker_frame stops publishing its own
  // (one parent only) and says so.
  geometry_msgs::TransformStamped other;
  other.header.stamp = ros::Time::now();
  other.header.frame_id = "earth";
  other.child_frame_id = "mav/odom";
  other.transform.rotation.w = 1.0;
  broadcaster_.sendTransform(other);
  EXPECT_TRUE(waitFor([&] {
    return status_message_.find("another node publishes the parent of mav/odom") !=
           std::string::npos;
  }));
  // Had it gone on (10 Hz), the latest parent of mav/odom would be hull again.
  ros::Duration(0.3).sleep();
  other.header.stamp = ros::Time::now();
  broadcaster_.sendTransform(other);
  ros::Duration(0.6).sleep();
  std::string parent;
  EXPECT_TRUE(buffer_._getParent("mav/odom", ros::Time(0), parent));
  EXPECT_EQ(parent, "earth") << "marker_frame still publishes hull -> mav/odom";

  // ~reset forgets the alignment.
  std_srvs::Empty srv;
  ASSERT_TRUE(ros::service::call("/marker_frame/reset", srv));
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_marker_frame_node");
  ros::AsyncSpinner spinner(2);
  spinner.start();
  const int result = RUN_ALL_TESTS();
  ros::shutdown();
  return result;
}
