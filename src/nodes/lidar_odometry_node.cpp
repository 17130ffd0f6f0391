// lidar_odometry: LiDAR-only edge odometry (odometry::LidarOdometry) on the
// sweeps of `points`. Publishes ~odom (nav_msgs/Odometry), the tf
// odom_frame -> base_frame, ~path, the edges of each sweep on ~edges and the
// local map on ~local_map (latched, throttled); services ~save_trajectory (TUM)
// and ~save_map (PLY). The extrinsic base_frame <- sensor comes from tf.
//
// Sweeps are processed in a worker thread; a sweep that arrives while the
// previous one is still being processed is dropped and counted. The worker
// publishes a sweep's results after it is marked idle, so a sweep sent on
// receipt of the previous odometry is never dropped.

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/common/work_slot.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/ros/save_file.h"

using namespace hull_modelling;

namespace {

struct NodeConfig {
  odometry::OdometryConfig odometry;
  std::string odom_frame;  ///< default "<robot>/odom"
  std::string base_frame;  ///< default "<robot>/base_link"
  bool publish_tf = true;
  double tf_timeout = 0.5;        ///< s to wait for the extrinsic of a sweep
  double local_map_period = 1.0;  ///< s (wall time) between local map messages
  double stats_period = 10.0;     ///< s (wall time) between statistics lines
  double warning_period = 5.0;    ///< s between repeats of a throttled warning
};

/// Reads a non-negative integer parameter into a size_t.
void paramSize(const ros::NodeHandle& nh, const std::string& name, size_t* value) {
  int v = static_cast<int>(*value);
  nh.param(name, v, v);
  *value = static_cast<size_t>(std::max(0, v));
}

NodeConfig readConfig(const ros::NodeHandle& nh) {
  NodeConfig c;
  std::string robot = "mav";
  nh.param("robot", robot, robot);
  nh.param("odom_frame", c.odom_frame, robot + "/odom");
  nh.param("base_frame", c.base_frame, robot + "/base_link");
  nh.param("publish_tf", c.publish_tf, c.publish_tf);
  nh.param("tf_timeout", c.tf_timeout, c.tf_timeout);
  nh.param("local_map_period", c.local_map_period, c.local_map_period);
  nh.param("stats_period", c.stats_period, c.stats_period);
  nh.param("warning_period", c.warning_period, c.warning_period);

  odometry::FeatureConfig& f = c.odometry.features;
  nh.param("r_min", f.r_min, f.r_min);
  nh.param("r_max", f.r_max, f.r_max);
  nh.param("robot_radius", f.robot_radius, f.robot_radius);
  nh.param("scan_lines", f.scan_lines, f.scan_lines);
  nh.param("vertical_fov", f.vertical_fov, f.vertical_fov);
  // FeatureConfig::neighbours; "neighbours" is the k of the line fits.
  nh.param("curvature_neighbours", f.neighbours, f.neighbours);
  nh.param("sectors", f.sectors, f.sectors);
  nh.param("edges_per_sector", f.edges_per_sector, f.edges_per_sector);
  nh.param("curvature_threshold", f.curvature_threshold, f.curvature_threshold);
  nh.param("planes", f.planes, f.planes);
  nh.param("planes_per_sector", f.planes_per_sector, f.planes_per_sector);
  nh.param("plane_threshold", f.plane_threshold, f.plane_threshold);
  nh.param("occlusion_ratio", f.occlusion_ratio, f.occlusion_ratio);
  nh.param("parallel_ratio", f.parallel_ratio, f.parallel_ratio);
  nh.param("max_gap", f.max_gap, f.max_gap);
  nh.param("top_edges_per_sector", f.top_edges_per_sector, f.top_edges_per_sector);

  odometry::OdometryConfig& o = c.odometry;
  nh.param("map_cell_size", o.map_cell_size, o.map_cell_size);
  nh.param("map_voxel_size", o.map_voxel_size, o.map_voxel_size);
  nh.param("local_map_radius", o.local_map_radius, o.local_map_radius);
  nh.param("local_map_update_distance", o.local_map_update_distance, o.local_map_update_distance);
  nh.param("local_map_update_angle", o.local_map_update_angle, o.local_map_update_angle);
  nh.param("local_map_update_sweeps", o.local_map_update_sweeps, o.local_map_update_sweeps);
  nh.param("asynchronous_mapping", o.asynchronous_mapping, o.asynchronous_mapping);
  nh.param("neighbours", o.neighbours, o.neighbours);
  nh.param("max_neighbour_distance", o.max_neighbour_distance, o.max_neighbour_distance);
  nh.param("linearity", o.linearity, o.linearity);
  nh.param("planarity", o.planarity, o.planarity);
  nh.param("max_fit_spread", o.max_fit_spread, o.max_fit_spread);
  nh.param("min_fit_extent", o.min_fit_extent, o.min_fit_extent);
  nh.param("association_passes", o.association_passes, o.association_passes);
  nh.param("solver_iterations", o.solver_iterations, o.solver_iterations);
  nh.param("correspondence_sigma", o.correspondence_sigma, o.correspondence_sigma);
  nh.param("robust_loss", o.robust_loss, o.robust_loss);
  nh.param("near_range", o.near_range, o.near_range);
  nh.param("consistency_sigma", o.consistency_sigma, o.consistency_sigma);
  nh.param("consistency_rate", o.consistency_rate, o.consistency_rate);
  nh.param("prior_translation_sigma", o.prior_translation_sigma, o.prior_translation_sigma);
  nh.param("prior_rotation_sigma", o.prior_rotation_sigma, o.prior_rotation_sigma);
  paramSize(nh, "min_edges", &o.min_edges);
  nh.param("weak_direction_ratio", o.weak_direction_ratio, o.weak_direction_ratio);
  nh.param("deskew", o.deskew, o.deskew);
  nh.param("refine_after_deskew", o.refine_after_deskew, o.refine_after_deskew);
  nh.param("threads", o.threads, o.threads);
  return c;
}

/// The first parameter that cannot work, or an empty string.
std::string checkConfig(const NodeConfig& c) {
  const odometry::OdometryConfig& o = c.odometry;
  const odometry::FeatureConfig& f = o.features;
  if (c.odom_frame.empty() || c.base_frame.empty()) return "odom_frame and base_frame must be set";
  if (c.odom_frame == c.base_frame) return "odom_frame and base_frame must differ";
  if (!(f.r_min >= 0 && f.r_max > f.r_min)) return "need 0 <= r_min < r_max";
  if (f.scan_lines < 1 || f.sectors < 1 || f.edges_per_sector < 1 || f.neighbours < 1)
    return "scan_lines, sectors, edges_per_sector and curvature_neighbours must be positive";
  if (!(o.map_cell_size > 0 && o.map_voxel_size > 0 && o.local_map_radius > 0))
    return "map_cell_size, map_voxel_size and local_map_radius must be positive";
  if (f.top_edges_per_sector < 0) return "top_edges_per_sector must be >= 0";
  if (o.neighbours < 2) return "neighbours must be at least 2";
  if (o.association_passes < 1 || o.solver_iterations < 1 || o.threads < 1)
    return "association_passes, solver_iterations and threads must be positive";
  if (!(o.correspondence_sigma > 0 && o.robust_loss > 0 && o.near_range > 0 &&
        o.prior_translation_sigma > 0 && o.prior_rotation_sigma > 0))
    return "correspondence_sigma, robust_loss, near_range and the prior sigmas must be positive";
  if (!(o.consistency_sigma >= 0 && o.consistency_rate > 0 && o.consistency_rate <= 1))
    return "need consistency_sigma >= 0 and 0 < consistency_rate <= 1";
  if (!(o.weak_direction_ratio >= 0)) return "weak_direction_ratio must be >= 0";
  return "";
}

const char* statusName(odometry::OdometryResult::Status s) {
  using S = odometry::OdometryResult::Status;
  switch (s) {
    case S::kTracking:
      return "tracking";
    case S::kFirst:
      return "first";
    case S::kFeatureless:
      return "featureless";
    case S::kSkipped:
      return "skipped";
    case S::kReset:
      return "reset";
  }
  return "?";
}

sensor_msgs::PointCloud2 pointsMsg(const std::vector<Eigen::Vector3f>& points,
                                   const std::string& frame, const ros::Time& stamp) {
  common::PointCloud cloud;
  cloud.frame_id = frame;
  cloud.points = points;
  cloud.width = static_cast<uint32_t>(points.size());
  sensor_msgs::PointCloud2 msg = conversions::toMsg(cloud);
  msg.header.stamp = stamp;
  return msg;
}

class LidarOdometryNode {
 public:
  LidarOdometryNode(ros::NodeHandle nh, ros::NodeHandle pnh, NodeConfig config)
      : nh_(nh),
        pnh_(pnh),
        config_(std::move(config)),
        tf_listener_(std::make_unique<tf2_ros::TransformListener>(tf_buffer_)) {
    odom_pub_ = pnh_.advertise<nav_msgs::Odometry>("odom", 10);
    path_pub_ = pnh_.advertise<nav_msgs::Path>("path", 1);
    edges_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("edges", 1);
    local_map_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("local_map", 1, true);
    save_trajectory_srv_ =
        pnh_.advertiseService("save_trajectory", &LidarOdometryNode::saveTrajectory, this);
    save_map_srv_ = pnh_.advertiseService("save_map", &LidarOdometryNode::saveMap, this);
    path_.header.frame_id = config_.odom_frame;
    worker_ = std::thread([this] { workLoop(); });
    sub_ = nh_.subscribe("points", 1, &LidarOdometryNode::pointsCallback, this);
    if (config_.stats_period > 0) {
      stats_timer_ = nh_.createWallTimer(ros::WallDuration(config_.stats_period),
                                         [this](const ros::WallTimerEvent&) { logStats(); });
    }
    ROS_INFO("lidar_odometry: sweeps on %s, odometry %s -> %s%s", sub_.getTopic().c_str(),
             config_.odom_frame.c_str(), config_.base_frame.c_str(),
             config_.publish_tf ? " (published on tf)" : "");
  }

  ~LidarOdometryNode() {
    slot_.close();
    if (worker_.joinable()) worker_.join();
  }

 private:
  // Hands the sweep to the worker unless it is busy with the previous one.
  void pointsCallback(const sensor_msgs::PointCloud2::ConstPtr& msg) { slot_.put(msg); }

  void workLoop() {
    while (const std::optional<sensor_msgs::PointCloud2::ConstPtr> taken = slot_.take()) {
      const sensor_msgs::PointCloud2::ConstPtr& msg = *taken;
      try {
        processSweep(*msg);
      } catch (const std::exception& e) {
        ++skipped_;
        ROS_WARN_THROTTLE(config_.warning_period, "lidar_odometry: sweep at %.3f failed: %s",
                          msg->header.stamp.toSec(), e.what());
      }
      markIdle();
    }
  }

  // The next sweep may come: processing is done (publishing does not count).
  void markIdle() { slot_.done(); }

  // The extrinsic base_frame <- frame, cached once found (it is static).
  bool extrinsic(const std::string& frame, Eigen::Isometry3d* base_T_sensor) {
    if (odometry_) {
      if (frame == sensor_frame_) return true;
      ROS_WARN_THROTTLE(config_.warning_period,
                        "lidar_odometry: sweep in frame '%s' skipped; the odometry runs on "
                        "'%s'",
                        frame.c_str(), sensor_frame_.c_str());
      return false;
    }
    std::string error;
    if (!tf_buffer_.canTransform(config_.base_frame, frame, ros::Time(0),
                                 ros::Duration(config_.tf_timeout), &error)) {
      ROS_WARN_THROTTLE(config_.warning_period,
                        "lidar_odometry: no transform %s <- %s (%s); sweep skipped",
                        config_.base_frame.c_str(), frame.c_str(), error.c_str());
      return false;
    }
    *base_T_sensor =
        tf2::transformToEigen(tf_buffer_.lookupTransform(config_.base_frame, frame, ros::Time(0)));
    return true;
  }

  void processSweep(const sensor_msgs::PointCloud2& msg) {
    common::PointCloud sweep;
    try {
      sweep = conversions::fromMsg(msg);
    } catch (const std::exception& e) {
      ++skipped_;
      ROS_WARN_THROTTLE(config_.warning_period, "lidar_odometry: malformed sweep skipped: %s",
                        e.what());
      return;
    }
    if (msg.header.frame_id.empty()) {
      ++skipped_;
      ROS_WARN_THROTTLE(config_.warning_period, "lidar_odometry: sweep without frame_id skipped");
      return;
    }
    Eigen::Isometry3d base_T_sensor = Eigen::Isometry3d::Identity();
    if (!extrinsic(msg.header.frame_id, &base_T_sensor)) {
      ++skipped_;
      return;
    }

    odometry::OdometryResult result;
    size_t poses = 0;
    {
      std::lock_guard<std::mutex> lock(core_mutex_);
      if (!odometry_) {
        config_.odometry.base_T_sensor = base_T_sensor;
        sensor_frame_ = msg.header.frame_id;
        odometry_ = std::make_unique<odometry::LidarOdometry>(config_.odometry);
        tf_listener_.reset();
        const Eigen::Vector3d t = base_T_sensor.translation();
        ROS_INFO("lidar_odometry: extrinsic %s <- %s: translation %.3f %.3f %.3f m",
                 config_.base_frame.c_str(), sensor_frame_.c_str(), t.x(), t.y(), t.z());
      }
      const size_t before = odometry_->trajectory().size();
      result = odometry_->process(sweep);
      poses = odometry_->trajectory().size();
      if (result.status == odometry::OdometryResult::Status::kReset || poses < before) {
        ROS_WARN("lidar_odometry: time went backwards (bag looped?): odometry reset");
        path_.poses.clear();
        has_previous_ = false;
      }
    }
    using S = odometry::OdometryResult::Status;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      times_.push_back(result.seconds);
    }
    if (result.status == S::kSkipped) {
      ++skipped_;
      ROS_WARN_THROTTLE(config_.warning_period, "lidar_odometry: sweep at %.3f skipped: %s",
                        result.stamp, result.message.c_str());
      return;
    }
    ++processed_;
    if (result.status == S::kFeatureless) {
      ROS_WARN_THROTTLE(config_.warning_period, "lidar_odometry: featureless sweep at %.3f: %s",
                        result.stamp, result.message.c_str());
    } else if (result.weak.count > 0) {
      ++weak_;
      ROS_WARN_THROTTLE(config_.warning_period, "lidar_odometry: weak registration at %.3f: %s",
                        result.stamp, result.message.c_str());
    }
    ROS_DEBUG(
        "lidar_odometry: %s sweep at %.3f, %zu edges, %zu correspondences, %.1f ms (%zu "
        "poses)",
        statusName(result.status), result.stamp, result.edges, result.correspondences,
        1e3 * result.seconds, poses);
    markIdle();
    publish(msg.header.stamp, result);
  }

  void publish(const ros::Time& stamp, const odometry::OdometryResult& result) {
    const Eigen::Isometry3d& pose = result.odom_T_base;
    nav_msgs::Odometry odom;
    odom.header.stamp = stamp;
    odom.header.frame_id = config_.odom_frame;
    odom.child_frame_id = config_.base_frame;
    odom.pose.pose = tf2::toMsg(pose);
    // Velocities in base_frame from the previous pose.
    const double dt = has_previous_ ? result.stamp - previous_stamp_ : 0.0;
    if (dt > 0) {
      const Eigen::Isometry3d motion = previous_pose_.inverse() * pose;
      const Eigen::AngleAxisd rotation(motion.rotation());
      tf2::toMsg(Eigen::Vector3d(motion.translation() / dt), odom.twist.twist.linear);
      tf2::toMsg(Eigen::Vector3d(rotation.axis() * rotation.angle() / dt),
                 odom.twist.twist.angular);
    }
    previous_pose_ = pose;
    previous_stamp_ = result.stamp;
    has_previous_ = true;
    odom_pub_.publish(odom);

    if (config_.publish_tf) {
      geometry_msgs::TransformStamped t = tf2::eigenToTransform(pose);
      t.header.stamp = stamp;
      t.header.frame_id = config_.odom_frame;
      t.child_frame_id = config_.base_frame;
      tf_broadcaster_.sendTransform(t);
    }

    geometry_msgs::PoseStamped p;
    p.header = odom.header;
    p.pose = odom.pose.pose;
    path_.header.stamp = stamp;
    path_.poses.push_back(p);
    if (path_pub_.getNumSubscribers() > 0) path_pub_.publish(path_);

    const bool registered = result.status != odometry::OdometryResult::Status::kFeatureless;
    if (registered && edges_pub_.getNumSubscribers() > 0) {
      std::vector<Eigen::Vector3f> edges;
      {
        std::lock_guard<std::mutex> lock(core_mutex_);
        edges = odometry_->lastEdges();
      }
      edges_pub_.publish(pointsMsg(edges, config_.odom_frame, stamp));
    }

    const ros::WallTime now = ros::WallTime::now();
    if (last_local_map_.isZero() || (now - last_local_map_).toSec() >= config_.local_map_period) {
      std::vector<Eigen::Vector3f> map;
      {
        std::lock_guard<std::mutex> lock(core_mutex_);
        map = odometry_->localMapPoints();
      }
      if (!map.empty()) {
        local_map_pub_.publish(pointsMsg(map, config_.odom_frame, stamp));
        last_local_map_ = now;
      }
    }
  }

  bool saveTrajectory(SaveFile::Request& req, SaveFile::Response& res) {
    common::Trajectory trajectory;
    {
      std::lock_guard<std::mutex> lock(core_mutex_);
      if (odometry_) trajectory = odometry_->trajectory();
    }
    return nodes::answerSaveFile("lidar_odometry", "saving", req.path, res, [&] {
      common::writeTum(req.path, trajectory);
      return std::to_string(trajectory.size()) + " poses written to " + req.path;
    });
  }

  bool saveMap(SaveFile::Request& req, SaveFile::Response& res) {
    common::PointCloud cloud;
    {
      std::lock_guard<std::mutex> lock(core_mutex_);
      if (odometry_) {
        odometry_->waitForMapping();
        cloud.points = odometry_->mapPoints();
      }
    }
    cloud.frame_id = config_.odom_frame;
    cloud.width = static_cast<uint32_t>(cloud.points.size());
    return nodes::answerSaveFile("lidar_odometry", "saving", req.path, res, [&] {
      common::writePly(req.path, cloud);
      return std::to_string(cloud.size()) + " map points written to " + req.path;
    });
  }

  void logStats() {
    std::vector<double> times;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      times.swap(times_);
    }
    const double median = common::percentile(times, 0.5);
    const size_t dropped = slot_.dropped();
    ROS_INFO(
        "lidar_odometry: %zu sweeps processed (%zu with weak directions), %zu dropped (busy), "
        "%zu skipped; median %.1f ms over the last %zu",
        processed_.load(), weak_.load(), dropped, skipped_.load(), 1e3 * median, times.size());
  }

  ros::NodeHandle nh_, pnh_;
  NodeConfig config_;
  tf2_ros::Buffer tf_buffer_;
  /// Dropped once the extrinsic is known: no /tf traffic to decode afterwards.
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  ros::Subscriber sub_;
  ros::Publisher odom_pub_, path_pub_, edges_pub_, local_map_pub_;
  ros::ServiceServer save_trajectory_srv_, save_map_srv_;
  ros::WallTimer stats_timer_;

  /// The sweep handed to the worker; busy until markIdle(), it counts the sweeps
  /// dropped meanwhile.
  common::WorkSlot<sensor_msgs::PointCloud2::ConstPtr> slot_{
      common::WorkSlot<sensor_msgs::PointCloud2::ConstPtr>::Policy::kDropWhileBusy};
  std::thread worker_;

  std::mutex core_mutex_;  // guards odometry_ between the worker and the services
  std::unique_ptr<odometry::LidarOdometry> odometry_;
  std::string sensor_frame_;

  // Used by the worker only.
  nav_msgs::Path path_;
  Eigen::Isometry3d previous_pose_ = Eigen::Isometry3d::Identity();
  double previous_stamp_ = 0.0;
  bool has_previous_ = false;
  ros::WallTime last_local_map_;

  std::atomic<size_t> processed_{0}, skipped_{0}, weak_{0};
  std::mutex stats_mutex_;
  std::vector<double> times_;  ///< processing times since the last statistics line
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "lidar_odometry");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  const NodeConfig config = readConfig(pnh);
  const std::string problem = checkConfig(config);
  if (!problem.empty()) {
    ROS_FATAL("lidar_odometry: bad parameters: %s", problem.c_str());
    return 1;
  }
  LidarOdometryNode node(nh, pnh, config);
  ros::spin();
  return 0;
}
