// mono_odometry: monocular visual odometry (fusion::MonoOdometry) on a camera's
// images, up to scale. Publishes ~odom (nav_msgs/Odometry: the camera optical
// frame in ODOM_FRAME, the first keyframe of the current map), ~features (the
// tracked map points in the camera optical frame, PointCloud2 x y z u v, u v
// their pixels: the shape a monocular SLAM system can be bridged to), ~new_map
// (std_msgs/UInt32, latched: the id of each map started, after a loss or a
// time jump back) and, when publish_tf, ODOM_FRAME -> camera frame on tf.
// Images before a CameraInfo, of another size, of an unknown encoding, or
// with a stamp that repeats or goes back are skipped and counted (a jump back
// beyond time_jump, a bag that loops, starts a new map); /diagnostics tells.

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/UInt32.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/transform_broadcaster.h>

#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/ros/feature_conversions.h"
#include "hull_modelling/ros/image_conversions.h"
#include "hull_modelling/ros/mono_odometry_parameters.h"

namespace hull_modelling {
namespace {

struct NodeConfig {
  fusion::MonoOdometryConfig odometry;
  std::string odom_frame;          ///< default "<robot>/vo_odom"
  bool publish_tf = false;         ///< ODOM_FRAME -> the camera frame
  double time_jump = 1.0;          ///< s; a stamp this far back starts a new map
  double diagnostic_period = 1.0;  ///< s (wall)
  double warning_period = 5.0;     ///< s between repeats of a throttled warning
};

NodeConfig readConfig(const ros::NodeHandle& nh) {
  NodeConfig c;
  std::string robot = "auv";
  nh.param("robot", robot, robot);
  nh.param("odom_frame", c.odom_frame, robot + "/vo_odom");
  nh.param("publish_tf", c.publish_tf, c.publish_tf);
  nh.param("time_jump", c.time_jump, c.time_jump);
  nh.param("diagnostic_period", c.diagnostic_period, c.diagnostic_period);
  nh.param("warning_period", c.warning_period, c.warning_period);
  conversions::readParameters(nh, conversions::monoOdometryParameters(&c.odometry));
  c.odometry.validate();
  if (c.odom_frame.empty() || !(c.time_jump > 0) || !(c.diagnostic_period > 0)) {
    throw std::invalid_argument("need odom_frame, and time_jump and diagnostic_period > 0");
  }
  return c;
}

const char* stateName(fusion::TrackingState s) {
  switch (s) {
    case fusion::TrackingState::kInitializing:
      return "initializing";
    case fusion::TrackingState::kTracking:
      return "tracking";
    case fusion::TrackingState::kLost:
      return "lost";
  }
  return "?";
}

class MonoOdometryNode {
 public:
  MonoOdometryNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, const NodeConfig& c) : config_(c) {
    odom_pub_ = pnh.advertise<nav_msgs::Odometry>("odom", 10);
    features_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("features", 2);
    new_map_pub_ = pnh.advertise<std_msgs::UInt32>("new_map", 1, true);
    reset_srv_ = pnh.advertiseService("reset", &MonoOdometryNode::reset, this);
    // One image at a time, the latest: a frame that waits is a frame late.
    image_sub_ = nh.subscribe("image", 1, &MonoOdometryNode::image, this);
    info_sub_ = nh.subscribe("camera_info", 1, &MonoOdometryNode::cameraInfo, this);
    updater_.setHardwareID(image_sub_.getTopic());
    updater_.add("odometry", this, &MonoOdometryNode::diagnose);
    diagnostic_timer_ =
        nh.createWallTimer(ros::WallDuration(config_.diagnostic_period),
                           [this](const ros::WallTimerEvent&) { updater_.force_update(); });
    ROS_INFO("mono_odometry: images on %s (camera info on %s), poses up to scale in '%s'",
             image_sub_.getTopic().c_str(), info_sub_.getTopic().c_str(),
             config_.odom_frame.c_str());
  }

 private:
  void skip(size_t* counter, const std::string& why) {
    ++*counter;
    last_skip_ = why;
    ROS_WARN_THROTTLE(config_.warning_period, "mono_odometry: %s", why.c_str());
  }

  void cameraInfo(const sensor_msgs::CameraInfo::ConstPtr& msg) {
    frames::CameraModel camera;
    try {
      camera = conversions::fromMsg(*msg);
    } catch (const std::exception& e) {
      skip(&bad_camera_info_, std::string("camera info refused: ") + e.what());
      return;
    }
    if (odometry_ && camera.width == camera_.width && camera.height == camera_.height &&
        camera.fx == camera_.fx && camera.fy == camera_.fy && camera.cx == camera_.cx &&
        camera.cy == camera_.cy) {
      return;
    }
    if (odometry_) ROS_WARN("mono_odometry: the camera's calibration changed; a new map follows");
    camera_ = camera;
    odometry_ = std::make_unique<fusion::MonoOdometry>(camera_, config_.odometry);
    last_stamp_.reset();
  }

  void image(const sensor_msgs::Image::ConstPtr& msg) {
    ++received_;
    if (!odometry_) return skip(&skipped_no_camera_, "no camera_info yet");
    const double stamp = msg->header.stamp.toSec();
    if (last_stamp_ && stamp <= *last_stamp_) {
      if (*last_stamp_ - stamp <= config_.time_jump) {
        return skip(&skipped_stamp_, "an image stamp repeats or goes back");
      }
      ROS_WARN("mono_odometry: time jumped back %.1f s (a bag that loops?): a new map",
               *last_stamp_ - stamp);
      odometry_->reset();
      ++restarts_;
    }
    frames::GrayImage gray;
    try {
      gray = conversions::grayFromMsg(*msg);
      if (static_cast<uint32_t>(gray.width) != camera_.width ||
          static_cast<uint32_t>(gray.height) != camera_.height) {
        throw std::invalid_argument("image of " + std::to_string(gray.width) + " x " +
                                    std::to_string(gray.height) + ", the camera's is " +
                                    std::to_string(camera_.width) + " x " +
                                    std::to_string(camera_.height));
      }
    } catch (const std::exception& e) {
      return skip(&skipped_malformed_, e.what());
    }
    last_stamp_ = stamp;
    const ros::WallTime start = ros::WallTime::now();
    const fusion::MonoFrame frame = odometry_->track(gray, stamp);
    const double ms = (ros::WallTime::now() - start).toSec() * 1e3;
    last_ = frame;
    last_.features.clear();
    ms_ = ms;
    ++tracked_frames_;
    poses_ += frame.has_pose;
    if (frame.new_map) {
      std_msgs::UInt32 id;
      id.data = frame.map_id;
      new_map_pub_.publish(id);
      ROS_INFO("mono_odometry: map %u started", frame.map_id);
    }
    if (!frame.has_pose) return;
    publish(*msg, frame);
  }

  void publish(const sensor_msgs::Image& msg, const fusion::MonoFrame& frame) {
    nav_msgs::Odometry odom;
    odom.header.stamp = msg.header.stamp;
    odom.header.frame_id = config_.odom_frame;
    odom.child_frame_id = msg.header.frame_id;
    odom.pose.pose = tf2::toMsg(frame.world_T_camera);
    odom_pub_.publish(odom);
    if (features_pub_.getNumSubscribers() > 0) {
      features_pub_.publish(conversions::featuresToMsg(msg.header, frame.features));
    }
    if (config_.publish_tf) {
      geometry_msgs::TransformStamped t = tf2::eigenToTransform(frame.world_T_camera);
      t.header = odom.header;
      t.child_frame_id = odom.child_frame_id;
      broadcaster_.sendTransform(t);
    }
  }

  bool reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    if (odometry_) odometry_->reset();
    ROS_INFO("mono_odometry: reset; the next images start a new map");
    return true;
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
    if (!odometry_) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no camera_info yet");
    } else if (last_.state == fusion::TrackingState::kLost) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "tracking lost");
    } else if (!last_skip_.empty()) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_skip_);
    } else {
      s.summary(diagnostic_msgs::DiagnosticStatus::OK, stateName(last_.state));
    }
    s.add("state", stateName(last_.state));
    s.add("map_id", last_.map_id);
    s.add("received", received_);
    s.add("tracked_frames", tracked_frames_);
    s.add("poses", poses_);
    s.add("keypoints", last_.keypoints);
    s.add("tracked_points", last_.tracked);
    s.add("ms_per_frame", ms_);
    s.add("skipped_no_camera", skipped_no_camera_);
    s.add("skipped_malformed", skipped_malformed_);
    s.add("skipped_stamp", skipped_stamp_);
    s.add("bad_camera_info", bad_camera_info_);
    s.add("time_jump_restarts", restarts_);
    s.add("last_skip", last_skip_);
    last_skip_.clear();
  }

  NodeConfig config_;
  frames::CameraModel camera_;
  std::unique_ptr<fusion::MonoOdometry> odometry_;
  std::optional<double> last_stamp_;
  ros::Publisher odom_pub_, features_pub_, new_map_pub_;
  ros::Subscriber image_sub_, info_sub_;
  ros::ServiceServer reset_srv_;
  ros::WallTimer diagnostic_timer_;
  diagnostic_updater::Updater updater_;
  tf2_ros::TransformBroadcaster broadcaster_;
  fusion::MonoFrame last_;
  // The callbacks and the diagnostic timer all run on the one spinner thread.
  size_t received_ = 0, tracked_frames_ = 0, poses_ = 0, skipped_no_camera_ = 0,
         skipped_malformed_ = 0, skipped_stamp_ = 0, bad_camera_info_ = 0, restarts_ = 0;
  double ms_ = 0.0;
  std::string last_skip_;
};

}  // namespace
}  // namespace hull_modelling

int main(int argc, char** argv) {
  ros::init(argc, argv, "mono_odometry");
  ros::NodeHandle nh, pnh("~");
  try {
    hull_modelling::MonoOdometryNode node(nh, pnh, hull_modelling::readConfig(pnh));
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("mono_odometry: %s", e.what());
    return 1;
  }
  return 0;
}
