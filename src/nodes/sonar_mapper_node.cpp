// sonar_mapper: the acoustic inspection map (sonar::SonarMapper, the pipeline
// offline_model --pipeline sonar drives) of the pings on `sonar`, each placed
// with tf world_frame <- the ping's frame at its stamp. Until world_frame exists
// on tf (for hull: no marker sighting yet) the map is made in odom_frame, and
// restarts in world_frame once it appears (odom_fallback false: the pings are
// dropped as waiting instead). Outputs, latched, at most publish_rate times a
// second and only when the map changed: ~map_markers (one CUBE_LIST of the
// occupied voxels) and ~cloud (the dense cloud) while subscribed, ~coverage
// (std_msgs/Float64, m^2); the counters on /diagnostics. Services: ~save_map
// (SaveFile: a directory for inspection_map.bt and sonar_cloud.ply) and ~reset
// (std_srvs/Empty). Pings are processed in a worker thread: one that arrives
// while another is processed is dropped as busy; malformed pings and pings
// without tf are skipped, counted and reported with a throttled warning.

#include <algorithm>
#include <array>
#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Float64.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <hull_modelling/ProjectedSonarImage.h>
#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/work_slot.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/ros/save_file.h"
#include "hull_modelling/ros/sonar_conversions.h"
#include "hull_modelling/sonar/sonar_mapper.h"
#include "sonar_mapper_params.h"

using namespace hull_modelling;
using Image = hull_modelling::ProjectedSonarImage;

namespace {

class SonarMapperNode {
 public:
  SonarMapperNode(ros::NodeHandle nh, ros::NodeHandle pnh, const nodes::SonarMapperNodeConfig& c)
      : config_(c), mapper_(c.mapper), buffer_(std::make_unique<tf2_ros::Buffer>()) {
    listener_ = std::make_unique<tf2_ros::TransformListener>(*buffer_);
    markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("map_markers", 1, true);
    cloud_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("cloud", 1, true);
    coverage_pub_ = pnh.advertise<std_msgs::Float64>("coverage", 1, true);
    services_ = {pnh.advertiseService("save_map", &SonarMapperNode::saveMap, this),
                 pnh.advertiseService("reset", &SonarMapperNode::reset, this)};
    worker_ = std::thread([this] { workLoop(); });
    // The pings have a queue and a thread of their own, so that a service or a
    // map message being built never holds them up; the callback only hands a ping
    // to the worker, so pings are dropped (and counted) by the slot, not the queue.
    ros::SubscribeOptions options = ros::SubscribeOptions::create<Image>(
        "sonar", 100, [this](const Image::ConstPtr& msg) { ping(msg); }, ros::VoidConstPtr(),
        &ping_queue_);
    sub_ = nh.subscribe(options);
    ping_spinner_.start();
    updater_.setHardwareID(sub_.getTopic());
    updater_.add("mapping", this, &SonarMapperNode::diagnose);
    publish_timer_ = nh.createWallTimer(ros::WallDuration(1.0 / config_.publish_rate),
                                        [this](const ros::WallTimerEvent&) { publishMap(); });
    diagnostic_timer_ =
        nh.createWallTimer(ros::WallDuration(config_.diagnostic_period),
                           [this](const ros::WallTimerEvent&) { updater_.force_update(); });
    ROS_INFO("sonar_mapper: pings on %s mapped in '%s'%s, %.3f m voxels of %d points",
             sub_.getTopic().c_str(), config_.world_frame.c_str(),
             config_.odom_fallback ? (" ('" + config_.odom_frame + "' until then)").c_str() : "",
             config_.mapper.map.resolution, mapper_.map().config().minPoints());
  }

  ~SonarMapperNode() {
    ping_spinner_.stop();
    slot_.close();
    if (worker_.joinable()) worker_.join();
  }

 private:
  void ping(const Image::ConstPtr& msg) {
    ++received_;
    last_ping_wall_ = ros::WallTime::now().toSec();
    slot_.put(msg);
  }

  void workLoop() {
    while (const std::optional<Image::ConstPtr> msg = slot_.take()) {
      try {
        handle(**msg);
      } catch (const std::exception& e) {  // not expected: the core reports, never throws
        ROS_ERROR_THROTTLE(config_.warning_period, "sonar_mapper: ping failed: %s", e.what());
      }
      slot_.done();
    }
  }

  // Records why a ping was not used (the mapper has counted it); mutex_ held.
  void warnLocked(const std::string& why) {
    last_skip_ = why;
    ROS_WARN_THROTTLE(config_.warning_period, "sonar_mapper: %s", why.c_str());
  }

  void handle(const Image& msg) {
    const sonar::Ping ping = conversions::pingFromMsg(msg);
    restartTfAfterTimeJump();
    const std::string frame = buffer_->_frameExists(config_.world_frame) ? config_.world_frame
                              : config_.odom_fallback                    ? config_.odom_frame
                                                                         : std::string();
    std::optional<Eigen::Isometry3d> world_T_sonar;
    std::string error = "the ping has no frame_id";
    if (!frame.empty() && !ping.frame_id.empty() &&
        buffer_->canTransform(frame, ping.frame_id, msg.header.stamp,
                              ros::Duration(config_.tf_timeout), &error)) {
      try {
        world_T_sonar =
            tf2::transformToEigen(buffer_->lookupTransform(frame, ping.frame_id, msg.header.stamp));
      } catch (const tf2::TransformException& e) {
        error = e.what();
      }
    }
    const std::string at = " at " + std::to_string(ping.stamp);
    std::lock_guard<std::mutex> lock(mutex_);
    ++handled_;  // with the counters, so that the status shows them together
    syncBusyLocked();
    if (frame.empty()) {
      ++waiting_;
      return warnLocked(
          "waiting for " + config_.world_frame + ": not on tf yet (marker_frame " +
          "publishes it once the camera has seen the reference marker); ping dropped");
    }
    if (frame != map_frame_) {
      if (!map_frame_.empty()) {
        ROS_INFO("sonar_mapper: %s is on tf: the map restarts in it (%s in %s dropped)",
                 frame.c_str(), mapper_.summary().c_str(), map_frame_.c_str());
        mapper_.reset();
        ++restarts_;
      }
      map_frame_ = frame;
      ++version_;
    }
    if (!world_T_sonar) {
      mapper_.skip(sonar::SkipReason::kNoPose);
      return warnLocked("ping skipped: no transform " + frame + " <- '" + ping.frame_id + "'" + at +
                        " (" + error + ")");
    }
    const sonar::PingResult r = mapper_.process(ping, *world_T_sonar);
    if (!r.used) return warnLocked("malformed ping" + at + " skipped: " + r.error);
    last_stamp_ = msg.header.stamp;
    if (!r.points.empty()) ++version_;
  }

  // A clock that went back (a bag replayed again) leaves tf data from the future;
  // a new listener also receives the latched static transforms again.
  void restartTfAfterTimeJump() {
    const ros::Time now = ros::Time::now();
    if (now < last_now_) {
      ROS_WARN("sonar_mapper: time went back by %.3f s (bag looped?): tf buffer cleared",
               (last_now_ - now).toSec());
      listener_.reset();
      buffer_->clear();
      listener_ = std::make_unique<tf2_ros::TransformListener>(*buffer_);
    }
    last_now_ = now;
  }

  // The pings the slot dropped as busy, counted by the mapper; mutex_ held.
  void syncBusyLocked() {
    for (const size_t dropped = slot_.dropped(); busy_counted_ < dropped; ++busy_counted_) {
      mapper_.skip(sonar::SkipReason::kBusy);
    }
  }

  // The map messages that are behind the map: the big ones only while subscribed.
  void publishMap() {
    const bool markers = markers_pub_.getNumSubscribers() > 0;
    const bool cloud = cloud_pub_.getNumSubscribers() > 0;
    std::vector<sonar::OccupiedVoxel> voxels;
    common::PointCloud points;
    std_msgs::Float64 coverage;
    std_msgs::Header header;
    size_t version;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      version = version_;
      if (map_frame_.empty()) return;
      header.frame_id = map_frame_;
      header.stamp = last_stamp_;
      if (markers && version != published_[0]) voxels = mapper_.map().occupiedVoxels();
      if (cloud && version != published_[1]) points = mapper_.map().cloud();
      coverage.data = mapper_.map().coverageArea();
    }
    if (markers && version != published_[0]) {
      visualization_msgs::MarkerArray a;
      a.markers.push_back(
          conversions::toMarker(voxels, config_.mapper.map.resolution, config_.colour));
      a.markers[0].header = header;
      markers_pub_.publish(a);
      published_[0] = version;
    }
    if (cloud && version != published_[1]) {
      sensor_msgs::PointCloud2 msg = conversions::toMsg(points);
      msg.header = header;
      cloud_pub_.publish(msg);
      published_[1] = version;
    }
    if (version != published_[2]) {
      coverage_pub_.publish(coverage);
      published_[2] = version;
    }
  }

  bool saveMap(SaveFile::Request& req, SaveFile::Response& res) {
    const std::string dir = req.path.empty() ? config_.save_directory : req.path;
    return nodes::answerSaveFile("sonar_mapper", "saving the map to", dir, res, [&] {
      std::filesystem::create_directories(dir);
      std::lock_guard<std::mutex> lock(mutex_);
      mapper_.map().writeOctomap(dir + "/inspection_map.bt");
      mapper_.map().writeCloud(dir + "/sonar_cloud.ply");
      return std::to_string(mapper_.map().occupiedCount()) + " voxels (" +
             std::to_string(mapper_.map().coverageArea()) + " m^2, in " + map_frame_ +
             ") written to " + dir + "/inspection_map.bt and sonar_cloud.ply";
    });
  }

  bool reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      syncBusyLocked();
      mapper_.reset();
      ++version_;
    }
    ROS_INFO("sonar_mapper: map reset");
    publishMap();
    updater_.force_update();
    return true;
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
    using diagnostic_msgs::DiagnosticStatus;
    std::lock_guard<std::mutex> lock(mutex_);
    syncBusyLocked();
    const double now = ros::WallTime::now().toSec(), last = last_ping_wall_;
    const double age = now - (last > 0 ? last : start_), dt = now - last_diagnosis_;
    const size_t received = received_, used = mapper_.pingsUsed();
    size_t skipped = waiting_;
    s.add("received", received);
    s.add("handled", handled_);
    s.add("pings_used", used);
    for (size_t k = 0; k < sonar::kSkipReasons; ++k) {
      const auto reason = static_cast<sonar::SkipReason>(k);
      std::string key = std::string("skipped_") + sonar::skipReasonName(reason);
      std::replace(key.begin(), key.end(), ' ', '_');
      s.add(key, mapper_.skipped(reason));
      skipped += mapper_.skipped(reason);
    }
    s.add("waiting_for_world_frame", waiting_);
    s.add("returns", mapper_.returns());
    s.add("occupied_voxels", mapper_.map().occupiedCount());
    s.add("coverage_m2", mapper_.map().coverageArea());
    s.add("map_frame", map_frame_);
    s.add("map_restarts", restarts_);
    s.add("received_rate_hz", dt > 0 ? (received - reported_[0]) / dt : 0.0);
    s.add("used_rate_hz", dt > 0 && used >= reported_[1] ? (used - reported_[1]) / dt : 0.0);
    s.add("last_ping_age_s", last > 0 ? now - last : -1.0);
    s.add("last_skip", last_skip_);
    if (age > config_.stale_timeout) {
      s.summary(DiagnosticStatus::WARN, "stale input: no ping on " + sub_.getTopic() + " for " +
                                            std::to_string(age) + " s");
    } else if (skipped > reported_[2]) {
      s.summary(DiagnosticStatus::WARN, "pings skipped: " + last_skip_);
    } else if (map_frame_ != config_.world_frame) {
      s.summary(DiagnosticStatus::WARN,
                "mapping in " + config_.odom_frame + " until " + config_.world_frame + " is on tf");
    } else {
      s.summary(DiagnosticStatus::OK, "mapping");
    }
    last_diagnosis_ = now;
    reported_ = {received, used, skipped};
  }

  const nodes::SonarMapperNodeConfig config_;
  std::mutex mutex_;  // the mapper and the state below, between the worker and the outputs
  sonar::SonarMapper mapper_;
  std::string map_frame_, last_skip_;
  size_t version_ = 1, handled_ = 0, waiting_ = 0, restarts_ = 0, busy_counted_ = 0;
  ros::Time last_stamp_;                     // of the last ping used
  std::unique_ptr<tf2_ros::Buffer> buffer_;  // the worker's
  std::unique_ptr<tf2_ros::TransformListener> listener_;
  ros::Time last_now_;
  common::WorkSlot<Image::ConstPtr> slot_{
      common::WorkSlot<Image::ConstPtr>::Policy::kDropWhileBusy};
  std::thread worker_;
  ros::CallbackQueue ping_queue_;
  ros::AsyncSpinner ping_spinner_{1, &ping_queue_};
  ros::Subscriber sub_;
  ros::Publisher markers_pub_, cloud_pub_, coverage_pub_;
  std::vector<ros::ServiceServer> services_;
  ros::WallTimer publish_timer_, diagnostic_timer_;
  diagnostic_updater::Updater updater_;
  std::atomic<size_t> received_{0};
  std::atomic<double> last_ping_wall_{0.0};
  // The main thread's: the map version on ~map_markers, ~cloud, ~coverage.
  std::array<size_t, 3> published_{};
  const double start_ = ros::WallTime::now().toSec();
  double last_diagnosis_ = start_;
  std::array<size_t, 3> reported_{};  // received, used, skipped at the last status
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "sonar_mapper");
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<SonarMapperNode> node;
  try {
    node = std::make_unique<SonarMapperNode>(nh, pnh, nodes::readSonarMapperConfig(pnh));
  } catch (const std::invalid_argument& e) {
    ROS_FATAL("sonar_mapper: bad parameters: %s", e.what());
    return 1;
  }
  ros::spin();
  return 0;
}
