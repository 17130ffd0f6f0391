// sonar_camera_scale: the metric scale of monocular visual odometry from the
// forward-looking sonar (fusion::SonarCameraScale). Takes mono_odometry's
// `odom` and `features` (paired by stamp) and `new_map`, the sonar's pings on
// `sonar`, the camera's `camera_info`, and tf camera <- sonar at the first
// ping. Publishes ~scale (hull_modelling/ScaleEstimate) at each ping used,
// ~scaled_odom (the odometry with metric translation, in METRIC_FRAME) and
// ~scaled_points (the features, metric, x y z u v) at each frame once an
// estimate exists. Pings before the camera info or the transform, malformed
// pings and pings without a frame to match against are counted on
// /diagnostics; without matches the last estimate is kept and marked stale.

#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/UInt32.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include <hull_modelling/ProjectedSonarImage.h>
#include <hull_modelling/ScaleEstimate.h>

#include "hull_modelling/ros/feature_conversions.h"
#include "hull_modelling/ros/image_conversions.h"
#include "hull_modelling/ros/scale_parameters.h"
#include "hull_modelling/ros/sonar_conversions.h"
#include "hull_modelling/ros/sonar_parameters.h"

namespace hull_modelling {
namespace {

struct NodeConfig {
  fusion::SonarCameraScaleConfig scale;
  std::string metric_frame;        ///< default "<robot>/vo_metric"
  double tf_timeout = 0.5;         ///< s to wait for camera <- sonar
  double diagnostic_period = 1.0;  ///< s (wall)
  double warning_period = 5.0;     ///< s between repeats of a throttled warning
};

NodeConfig readConfig(const ros::NodeHandle& nh) {
  NodeConfig c;
  std::string robot = "auv";
  nh.param("robot", robot, robot);
  nh.param("metric_frame", c.metric_frame, robot + "/vo_metric");
  nh.param("tf_timeout", c.tf_timeout, c.tf_timeout);
  nh.param("diagnostic_period", c.diagnostic_period, c.diagnostic_period);
  nh.param("warning_period", c.warning_period, c.warning_period);
  double aperture_deg = c.scale.vertical_aperture * 180.0 / M_PI;
  conversions::readParameters(nh, conversions::scaleParameters(&c.scale, &aperture_deg));
  c.scale.vertical_aperture = aperture_deg * M_PI / 180.0;
  // The detector is sonar_mapper's, with its parameters' names.
  sonar::SonarMapperConfig mapper;
  mapper.detector = c.scale.detector;
  std::string cfar = sonar::cfarKindName(mapper.detector.cfar.kind);
  conversions::readParameters(nh, conversions::sonarParameters(&mapper, &cfar));
  mapper.detector.cfar.kind = sonar::parseCfarKind(cfar);
  c.scale.detector = mapper.detector;
  c.scale.validate();
  if (c.metric_frame.empty() || !(c.tf_timeout >= 0) || !(c.diagnostic_period > 0)) {
    throw std::invalid_argument("need metric_frame, tf_timeout >= 0 and diagnostic_period > 0");
  }
  return c;
}

class SonarCameraScaleNode {
 public:
  SonarCameraScaleNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, const NodeConfig& c)
      : config_(c), listener_(buffer_) {
    scale_pub_ = pnh.advertise<hull_modelling::ScaleEstimate>("scale", 10);
    odom_pub_ = pnh.advertise<nav_msgs::Odometry>("scaled_odom", 10);
    points_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("scaled_points", 2);
    subs_ = {nh.subscribe("odom", 20, &SonarCameraScaleNode::odometry, this),
             nh.subscribe("features", 20, &SonarCameraScaleNode::features, this),
             nh.subscribe("new_map", 5, &SonarCameraScaleNode::newMap, this),
             nh.subscribe("sonar", 10, &SonarCameraScaleNode::ping, this),
             nh.subscribe("camera_info", 1, &SonarCameraScaleNode::cameraInfo, this)};
    updater_.setHardwareID(subs_[3].getTopic());
    updater_.add("scale", this, &SonarCameraScaleNode::diagnose);
    diagnostic_timer_ =
        nh.createWallTimer(ros::WallDuration(config_.diagnostic_period),
                           [this](const ros::WallTimerEvent&) { updater_.force_update(); });
    ROS_INFO("sonar_camera_scale: pings on %s, odometry on %s, metric poses in '%s'",
             subs_[3].getTopic().c_str(), subs_[0].getTopic().c_str(),
             config_.metric_frame.c_str());
  }

 private:
  struct Pending {
    std::optional<nav_msgs::Odometry> odom;
    std::optional<sensor_msgs::PointCloud2> features;
  };

  void skip(size_t* counter, const std::string& why) {
    ++*counter;
    last_skip_ = why;
    ROS_WARN_THROTTLE(config_.warning_period, "sonar_camera_scale: %s", why.c_str());
  }

  void cameraInfo(const sensor_msgs::CameraInfo::ConstPtr& msg) {
    if (camera_) return;
    try {
      camera_ = conversions::fromMsg(*msg);
      camera_frame_ = msg->header.frame_id;
    } catch (const std::exception& e) {
      skip(&bad_camera_info_, std::string("camera info refused: ") + e.what());
    }
  }

  void newMap(const std_msgs::UInt32::ConstPtr& msg) { map_id_ = msg->data; }

  void odometry(const nav_msgs::Odometry::ConstPtr& msg) {
    Pending& p = pending_[msg->header.stamp.toSec()];
    p.odom = *msg;
    if (camera_frame_.empty()) camera_frame_ = msg->child_frame_id;
    frameReady(msg->header.stamp.toSec());
  }

  void features(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    pending_[msg->header.stamp.toSec()].features = *msg;
    frameReady(msg->header.stamp.toSec());
  }

  // A frame whose pose and features have both come goes to the pipeline; older
  // unpaired halves are dropped.
  void frameReady(double stamp) {
    const auto it = pending_.find(stamp);
    if (!it->second.odom || !it->second.features) {
      while (pending_.size() > 10) pending_.erase(pending_.begin());
      return;
    }
    const nav_msgs::Odometry odom = *it->second.odom;
    const sensor_msgs::PointCloud2 cloud = *it->second.features;
    pending_.erase(pending_.begin(), std::next(it));
    ++frames_;
    fusion::MonoFrame frame;
    frame.has_pose = true;
    frame.state = fusion::TrackingState::kTracking;
    frame.map_id = map_id_;
    tf2::fromMsg(odom.pose.pose, frame.world_T_camera);
    try {
      frame.features = conversions::featuresFromMsg(cloud);
    } catch (const std::exception& e) {
      return skip(&skipped_malformed_, e.what());
    }
    if (!pipeline_) {
      last_frame_ = frame;  // until the pipeline exists
      last_stamp_ = stamp;
      return;
    }
    pipeline_->addFrame(stamp, frame);
    publishScaled(odom, cloud.header, frame);
  }

  void publishScaled(const nav_msgs::Odometry& odom, const std_msgs::Header& header,
                     const fusion::MonoFrame& frame) {
    const std::optional<Eigen::Isometry3d> metric = pipeline_->metricPose();
    if (!metric) return;
    nav_msgs::Odometry out = odom;
    out.header.frame_id = config_.metric_frame;
    out.pose.pose = tf2::toMsg(*metric);
    odom_pub_.publish(out);
    if (points_pub_.getNumSubscribers() > 0) {
      points_pub_.publish(
          conversions::featuresToMsg(header, frame.features, pipeline_->estimate().scale));
    }
  }

  // The pipeline, once the camera and the transform camera <- sonar are known.
  bool ensurePipeline(const std::string& sonar_frame, const ros::Time& stamp) {
    if (pipeline_) return true;
    if (!camera_) {
      skip(&skipped_no_camera_, "no camera_info yet");
      return false;
    }
    if (camera_frame_.empty()) {
      skip(&skipped_no_tf_, "camera_info without a frame and no odometry yet");
      return false;
    }
    try {
      const geometry_msgs::TransformStamped t = buffer_.lookupTransform(
          camera_frame_, sonar_frame, stamp, ros::Duration(config_.tf_timeout));
      pipeline_ = std::make_unique<fusion::SonarCameraScale>(*camera_, tf2::transformToEigen(t),
                                                             config_.scale);
    } catch (const tf2::TransformException& e) {
      skip(&skipped_no_tf_, std::string("no transform camera <- sonar: ") + e.what());
      return false;
    }
    ROS_INFO("sonar_camera_scale: camera '%s' <- sonar '%s' found; estimating",
             camera_frame_.c_str(), sonar_frame.c_str());
    if (last_frame_) pipeline_->addFrame(last_stamp_, *last_frame_);
    return true;
  }

  void ping(const hull_modelling::ProjectedSonarImage::ConstPtr& msg) {
    ++received_;
    sonar::Ping ping;
    try {
      ping = conversions::pingFromMsg(*msg);
      sonar::validatePing(ping);
    } catch (const std::exception& e) {
      return skip(&skipped_malformed_, e.what());
    }
    if (!ensurePipeline(msg->header.frame_id, msg->header.stamp)) return;
    fusion::ScaleUpdate up;
    try {
      up = pipeline_->addPing(ping);
    } catch (const std::exception& e) {
      return skip(&skipped_malformed_, e.what());
    }
    if (!up.used) return skip(&skipped_no_frame_, "no visual frame near the ping");
    ++used_;
    matches_ += up.matches;
    const fusion::ScaleEstimate& e = up.estimate;
    if (!e.valid) return;
    hull_modelling::ScaleEstimate out;
    out.header = msg->header;
    out.scale = e.scale;
    out.standard_deviation = e.stddev;
    out.confidence_lower = e.lower;
    out.confidence_upper = e.upper;
    out.matches_used = static_cast<uint32_t>(e.used);
    out.matches_rejected = static_cast<uint32_t>(e.rejected);
    out.stale = e.stale;
    scale_pub_.publish(out);
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
    const fusion::ScaleEstimate e = pipeline_ ? pipeline_->estimate() : fusion::ScaleEstimate();
    if (!pipeline_) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                camera_ ? "waiting for tf camera <- sonar" : "no camera_info yet");
    } else if (!e.valid) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no estimate yet");
    } else if (e.stale) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "estimate stale (no fresh matches)");
    } else {
      s.summary(diagnostic_msgs::DiagnosticStatus::OK, "estimating");
    }
    s.add("received", received_);
    s.add("pings_used", used_);
    s.add("frames", frames_);
    s.add("matches", matches_);
    s.add("map_id", map_id_);
    s.add("scale", e.scale);
    s.add("standard_deviation", e.stddev);
    s.add("stale", e.stale);
    s.add("window_resets", e.resets);
    s.add("skipped_no_camera", skipped_no_camera_);
    s.add("skipped_no_tf", skipped_no_tf_);
    s.add("skipped_no_frame", skipped_no_frame_);
    s.add("skipped_malformed", skipped_malformed_);
    s.add("bad_camera_info", bad_camera_info_);
    s.add("last_skip", last_skip_);
    last_skip_.clear();
  }

  NodeConfig config_;
  tf2_ros::Buffer buffer_;
  tf2_ros::TransformListener listener_;
  std::optional<frames::CameraModel> camera_;
  std::string camera_frame_;
  std::unique_ptr<fusion::SonarCameraScale> pipeline_;
  std::map<double, Pending> pending_;
  std::optional<fusion::MonoFrame> last_frame_;
  double last_stamp_ = 0.0;
  uint32_t map_id_ = 1;
  ros::Publisher scale_pub_, odom_pub_, points_pub_;
  std::vector<ros::Subscriber> subs_;
  ros::WallTimer diagnostic_timer_;
  diagnostic_updater::Updater updater_;
  // The callbacks and the diagnostic timer all run on the one spinner thread.
  size_t received_ = 0, used_ = 0, frames_ = 0, matches_ = 0, skipped_no_camera_ = 0,
         skipped_no_tf_ = 0, skipped_no_frame_ = 0, skipped_malformed_ = 0, bad_camera_info_ = 0;
  std::string last_skip_;
};

}  // namespace
}  // namespace hull_modelling

int main(int argc, char** argv) {
  ros::init(argc, argv, "sonar_camera_scale");
  ros::NodeHandle nh, pnh("~");
  try {
    hull_modelling::SonarCameraScaleNode node(nh, pnh, hull_modelling::readConfig(pnh));
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("sonar_camera_scale: %s", e.what());
    return 1;
  }
  return 0;
}
