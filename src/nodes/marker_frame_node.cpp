// marker_frame: the hull frame from the robot's sightings of the marker bundle
// (frames::MarkerFramePipeline). For each image on `image` (with the latest
// `camera_info`), it detects the markers, estimates the camera's pose in
// world_frame and, with tf odom_frame <- camera at the image stamp, updates the
// alignment world_frame -> odom_frame. The alignment goes out on tf at
// publish_rate (stamped now) once a sighting has been made, and on ~alignment
// (PoseWithCovarianceStamped); every image's detections on ~detections.
// Another publisher of odom_frame's parent stops the tf output with an error.
// Images without camera_info, of another size, of an unknown encoding, or
// without tf are skipped or used without the alignment, and counted on
// /diagnostics. Service ~reset (std_srvs/Empty) forgets the alignment.

#include <atomic>
#include <mutex>
#include <string>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseWithCovarianceStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <hull_modelling/MarkerDetectionArray.h>

#include "hull_modelling/frames/marker_frame.h"
#include "hull_modelling/ros/image_conversions.h"
#include "marker_frame_params.h"

using namespace hull_modelling;

namespace {

diagnostic_msgs::KeyValue keyValue(const std::string& key, size_t value) {
  diagnostic_msgs::KeyValue kv;
  kv.key = key;
  kv.value = std::to_string(value);
  return kv;
}

class MarkerFrameNode {
 public:
  MarkerFrameNode(ros::NodeHandle nh, ros::NodeHandle pnh, nodes::MarkerFrameNodeConfig config)
      : config_(std::move(config)), pipeline_(config_.core), listener_(buffer_) {
    detections_pub_ = pnh.advertise<MarkerDetectionArray>("detections", 10);
    alignment_pub_ = pnh.advertise<geometry_msgs::PoseWithCovarianceStamped>("alignment", 10, true);
    status_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
    reset_srv_ = pnh.advertiseService("reset", &MarkerFrameNode::reset, this);
    info_sub_ = nh.subscribe("camera_info", 1, &MarkerFrameNode::cameraInfo, this);
    image_sub_ = nh.subscribe("image", 2, &MarkerFrameNode::image, this);
    tf_sub_ = nh.subscribe("/tf", 100, &MarkerFrameNode::otherTf, this);
    if (config_.publish_tf && config_.publish_rate > 0) {
      tf_timer_ = nh.createTimer(ros::Duration(1.0 / config_.publish_rate),
                                 [this](const ros::TimerEvent&) { publishTf(); });
    }
    status_timer_ = nh.createWallTimer(ros::WallDuration(config_.status_period),
                                       [this](const ros::WallTimerEvent&) { publishStatus(); });
    ROS_INFO("marker_frame: images on %s, %zu marker(s) in the bundle, alignment %s -> %s%s",
             image_sub_.getTopic().c_str(), config_.core.bundle.markers.size(),
             config_.world_frame.c_str(), config_.odom_frame.c_str(),
             config_.publish_tf ? " on tf" : "");
  }

 private:
  void cameraInfo(const sensor_msgs::CameraInfo::ConstPtr& msg) {
    try {
      const frames::CameraModel camera = conversions::fromMsg(*msg);
      std::lock_guard<std::mutex> lock(mutex_);
      camera_ = camera;
      has_camera_ = true;
    } catch (const std::exception& e) {
      ++bad_camera_info_;
      ROS_WARN_THROTTLE(config_.warning_period, "marker_frame: camera_info ignored: %s", e.what());
    }
  }

  void image(const sensor_msgs::Image::ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++received_;
    if (!has_camera_) {
      ++no_camera_info_;
      ROS_WARN_THROTTLE(config_.warning_period, "marker_frame: image skipped: no camera_info yet");
      return;
    }
    frames::GrayImage gray;
    try {
      gray = conversions::grayFromMsg(*msg);
    } catch (const std::exception& e) {
      ++malformed_;
      ROS_WARN_THROTTLE(config_.warning_period, "marker_frame: image skipped: %s", e.what());
      return;
    }
    const std::string frame =
        config_.camera_frame.empty() ? msg->header.frame_id : config_.camera_frame;
    Eigen::Isometry3d odom_T_camera;
    bool have_tf = false;
    std::string error;
    if (!frame.empty() && buffer_.canTransform(config_.odom_frame, frame, msg->header.stamp,
                                               ros::Duration(config_.tf_timeout), &error)) {
      odom_T_camera = tf2::transformToEigen(
          buffer_.lookupTransform(config_.odom_frame, frame, msg->header.stamp));
      have_tf = true;
    }
    frames::ImageResult r;
    try {
      r = pipeline_.processImage(msg->header.stamp.toSec(), gray, camera_,
                                 have_tf ? &odom_T_camera : nullptr);
    } catch (const std::exception& e) {
      ++size_mismatch_;
      ROS_WARN_THROTTLE(config_.warning_period, "marker_frame: image skipped: %s", e.what());
      return;
    }
    if (r.pose.valid && !have_tf) {
      ++no_tf_;
      ROS_WARN_THROTTLE(config_.warning_period,
                        "marker_frame: sighting not used: no transform %s <- '%s' at %.3f (%s)",
                        config_.odom_frame.c_str(), frame.c_str(), msg->header.stamp.toSec(),
                        error.c_str());
    } else if (r.pose.markers > 0 && !r.pose.valid) {
      ROS_DEBUG("marker_frame: pose rejected: %s", r.pose.reason.c_str());
    }
    publishDetections(*msg, r);
    if (r.sighting && pipeline_.alignment().valid()) {
      publishAlignment(msg->header.stamp);
      publishTfLocked(msg->header.stamp);
    }
  }

  void publishDetections(const sensor_msgs::Image& image, const frames::ImageResult& r) {
    MarkerDetectionArray a;
    a.header = image.header;
    for (const frames::MarkerDetection& d : r.detections) {
      MarkerDetection m;
      m.family = d.family;
      m.id = d.id;
      for (int k = 0; k < 4; ++k) {
        m.u[k] = d.corners[k].x();
        m.v[k] = d.corners[k].y();
      }
      m.hamming = d.hamming;
      m.decision_margin = d.decision_margin;
      m.in_bundle = config_.core.bundle.find(d.family, d.id) != nullptr;
      a.detections.push_back(m);
    }
    a.pose_valid = r.pose.valid;
    a.reason = r.pose.reason;
    if (r.pose.markers > 0) a.camera_pose = tf2::toMsg(r.pose.camera_T_hull.inverse());
    a.reprojection_error = r.pose.reprojection_error;
    a.ambiguity = r.pose.ambiguity;
    a.position_sigma = r.pose.position_sigma;
    a.distance = r.pose.distance;
    a.incidence = r.pose.incidence;
    a.markers_used = r.pose.markers;
    a.alignment = r.sighting ? frames::verdictName(r.verdict) : "";
    detections_pub_.publish(a);
  }

  void publishAlignment(const ros::Time& stamp) {
    geometry_msgs::PoseWithCovarianceStamped p;
    p.header.stamp = stamp;
    p.header.frame_id = config_.world_frame;
    p.pose.pose = tf2::toMsg(pipeline_.alignment().hullTOdom());
    const frames::Matrix6d& c = pipeline_.alignment().covariance();
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) p.pose.covariance[6 * i + j] = c(i, j);
    }
    alignment_pub_.publish(p);
  }

  void publishTf() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pipeline_.alignment().valid()) publishTfLocked(ros::Time::now());
  }

  void publishTfLocked(const ros::Time& stamp) {
    if (!config_.publish_tf || owner_conflict_) return;
    geometry_msgs::TransformStamped t = tf2::eigenToTransform(pipeline_.alignment().hullTOdom());
    t.header.stamp = stamp;
    t.header.frame_id = config_.world_frame;
    t.child_frame_id = config_.odom_frame;
    broadcaster_.sendTransform(t);
  }

  // Another node publishing odom_frame's parent: two parents break the tree.
  void otherTf(const ros::MessageEvent<tf2_msgs::TFMessage const>& event) {
    if (!config_.publish_tf || owner_conflict_ ||
        event.getPublisherName() == ros::this_node::getName()) {
      return;
    }
    for (const geometry_msgs::TransformStamped& t : event.getMessage()->transforms) {
      if (t.child_frame_id != config_.odom_frame) continue;
      owner_conflict_ = true;
      ROS_ERROR("marker_frame: %s publishes %s -> %s; not publishing %s -> %s (one parent only)",
                event.getPublisherName().c_str(), t.header.frame_id.c_str(),
                t.child_frame_id.c_str(), config_.world_frame.c_str(), config_.odom_frame.c_str());
      return;
    }
  }

  bool reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    std::lock_guard<std::mutex> lock(mutex_);
    pipeline_.reset();
    ROS_INFO("marker_frame: alignment reset");
    return true;
  }

  void publishStatus() {
    std::lock_guard<std::mutex> lock(mutex_);
    const frames::MarkerFramePipeline::Counters& c = pipeline_.counters();
    const frames::AlignmentFilter& a = pipeline_.alignment();
    diagnostic_msgs::DiagnosticStatus s;
    s.name = ros::this_node::getName() + ": alignment";
    s.level = owner_conflict_ || !a.valid() ? diagnostic_msgs::DiagnosticStatus::WARN
                                            : diagnostic_msgs::DiagnosticStatus::OK;
    s.message = owner_conflict_ ? "another node publishes the parent of " + config_.odom_frame
                : a.valid()     ? "aligned"
                                : "waiting for a sighting of the bundle";
    s.values = {keyValue("received", received_),
                keyValue("images", c.images),
                keyValue("with_bundle", c.with_bundle),
                keyValue("poses", c.poses),
                keyValue("rejected_poses", c.rejected_poses),
                keyValue("sightings_accepted", c.accepted),
                keyValue("sightings_rejected", c.rejected_sightings),
                keyValue("restarts", c.restarts),
                keyValue("sightings_in_estimate", a.sightings()),
                keyValue("skipped_no_camera_info", no_camera_info_),
                keyValue("skipped_malformed", malformed_),
                keyValue("skipped_size_mismatch", size_mismatch_),
                keyValue("bad_camera_info", bad_camera_info_),
                keyValue("poses_without_tf", no_tf_)};
    diagnostic_msgs::DiagnosticArray msg;
    msg.header.stamp = ros::Time::now();
    msg.status.push_back(s);
    status_pub_.publish(msg);
  }

  nodes::MarkerFrameNodeConfig config_;
  std::mutex mutex_;  // the pipeline and the camera, between callbacks and timers
  frames::MarkerFramePipeline pipeline_;
  frames::CameraModel camera_;
  bool has_camera_ = false;
  tf2_ros::Buffer buffer_;
  tf2_ros::TransformListener listener_;
  tf2_ros::TransformBroadcaster broadcaster_;
  ros::Publisher detections_pub_, alignment_pub_, status_pub_;
  ros::Subscriber info_sub_, image_sub_, tf_sub_;
  ros::ServiceServer reset_srv_;
  ros::Timer tf_timer_;
  ros::WallTimer status_timer_;
  std::atomic<bool> owner_conflict_{false};
  size_t received_ = 0, no_camera_info_ = 0, malformed_ = 0, size_mismatch_ = 0;
  size_t bad_camera_info_ = 0, no_tf_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "marker_frame");
  ros::NodeHandle nh, pnh("~");
  nodes::MarkerFrameNodeConfig config;
  try {
    config = nodes::readMarkerFrameConfig(pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("marker_frame: bad parameters: %s", e.what());
    return 1;
  }
  MarkerFrameNode node(nh, pnh, config);
  ros::spin();
  return 0;
}
