// image_footprints: the camera images placed on the hull (frames::FootprintPipeline,
// the pipeline offline_model drives) and the hull's inspection coverage by them
// (frames::CoverageMap). One image in every select_every, and every image a
// DefectReport names, is kept; its centre ray meets the hull mesh (the
// tsdf_mapper's shape_msgs/Mesh on `mesh`, or the PLY file mesh_file) or,
// without a mesh, the LiDAR points of the sweep on `points` closest in time
// (each point moved into world_frame with tf at its own time). The camera
// pose is tf world_frame <- the image's frame at its stamp.
// Publishes in world_frame ~footprints (MarkerArray: a sphere at each hit,
// yellow, red when a report marks it, with its label and score as text, and the
// outline as a line strip), ~coverage (a TRIANGLE_LIST marker, one colour per
// triangle: grey unseen, viridis by the number of images) and ~covered_share
// (std_msgs/Float64), both recomputed at most every coverage_period s when the
// footprints or the mesh changed. A worker thread does both the coverage and
// the BVH of each new mesh (used from the next period on), one at a time. ~save (SaveFile:
// a directory, default save_directory) writes footprints.csv/json,
// images/*.png (kept in memory as PNG until then) and coverage.ply/json.
// Images without camera_info, without tf at their stamp or without a depth are
// skipped and counted on /diagnostics with a throttled warning.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <shape_msgs/Mesh.h>
#include <std_msgs/Float64.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <hull_modelling/DefectReport.h>
#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/ros/footprint_conversions.h"
#include "hull_modelling/ros/image_conversions.h"
#include "hull_modelling/ros/mesh_conversions.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/ros/save_file.h"
#include "hull_modelling/tsdf/deskew.h"
#include "image_footprints_params.h"

namespace hull_modelling {
namespace {

using Points = std::vector<Eigen::Vector3f>;

class ImageFootprintsNode {
 public:
  ImageFootprintsNode(ros::NodeHandle& nh, ros::NodeHandle& pnh,
                      const nodes::ImageFootprintsNodeConfig& c)
      : config_(c),
        pipeline_(c.footprints),
        listener_(std::make_unique<tf2_ros::TransformListener>(buffer_)) {
    markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>(
        "footprints", 100, [this](const ros::SingleSubscriberPublisher& p) { p.publish(all()); });
    coverage_pub_ = pnh.advertise<visualization_msgs::Marker>("coverage", 1, true);
    share_pub_ = pnh.advertise<std_msgs::Float64>("covered_share", 1, true);
    save_srv_ = pnh.advertiseService("save", &ImageFootprintsNode::save, this);
    if (!config_.mesh_file.empty()) {
      useMesh(build(common::readPly(config_.mesh_file), config_.coverage));
    } else {
      subs_.push_back(nh.subscribe("mesh", 1, &ImageFootprintsNode::meshMsg, this));
    }
    subs_.push_back(nh.subscribe("camera_info", 1, &ImageFootprintsNode::cameraInfo, this));
    subs_.push_back(nh.subscribe("defect_reports", 100, &ImageFootprintsNode::report, this));
    subs_.push_back(nh.subscribe("points", 2, &ImageFootprintsNode::sweep, this));
    subs_.push_back(nh.subscribe("image", 10, &ImageFootprintsNode::image, this));
    updater_.setHardwareID(subs_.back().getTopic());
    updater_.add("footprints", this, &ImageFootprintsNode::diagnose);
    timers_ = {nh.createWallTimer(ros::WallDuration(config_.diagnostic_period),
                                  [this](const ros::WallTimerEvent&) { updater_.force_update(); }),
               nh.createWallTimer(ros::WallDuration(config_.coverage_period),
                                  [this](const ros::WallTimerEvent&) { tick(); })};
    ROS_INFO("image_footprints: images on %s placed in '%s' on %s", subs_.back().getTopic().c_str(),
             config_.world_frame.c_str(),
             config_.mesh_file.empty() ? "the mesh topic's mesh, or LiDAR until one comes"
                                       : config_.mesh_file.c_str());
  }

  ~ImageFootprintsNode() {
    if (worker_.joinable()) worker_.join();
  }

 private:
  // Counts a skipped input; the warning is throttled per reason (`key`, else the counter).
  void skip(size_t* counter, const std::string& why, const void* key = nullptr) {
    if (counter) ++*counter;
    ++skips_;
    last_skip_ = why;
    double& last = warned_[key ? key : counter];
    const double now = ros::WallTime::now().toSec();
    if (last > 0 && now - last < config_.warning_period) return;
    last = now;
    ROS_WARN("image_footprints: %s", why.c_str());
  }

  // A clock that went back (a bag replayed again) leaves tf data from the future;
  // a new listener also receives the latched static transforms again.
  void restartAfterTimeJump() {
    const ros::Time now = ros::Time::now();
    if (now < last_now_) {
      ROS_WARN("image_footprints: time went back by %.3f s (bag looped?): tf buffer cleared",
               (last_now_ - now).toSec());
      listener_.reset();
      buffer_.clear();
      listener_ = std::make_unique<tf2_ros::TransformListener>(buffer_);
      recent_.clear();
      sweeps_.clear();
    }
    last_now_ = now;
  }

  std::optional<Eigen::Isometry3d> pose(const std::string& frame, const ros::Time& stamp,
                                        std::string* error) {
    if (frame.empty()) return *error = "no frame_id", std::nullopt;
    if (!buffer_.canTransform(config_.world_frame, frame, stamp, ros::Duration(config_.tf_timeout),
                              error)) {
      return std::nullopt;
    }
    try {
      return tf2::transformToEigen(buffer_.lookupTransform(config_.world_frame, frame, stamp));
    } catch (const tf2::TransformException& e) {
      return *error = e.what(), std::nullopt;
    }
  }

  // A mesh and its CoverageMap (the BVH of the footprints' rays too; none
  // without triangles): built in the worker, about 1 s for 1 M triangles.
  using MeshAndMap = std::pair<std::shared_ptr<const common::TriangleMesh>,
                               std::shared_ptr<const frames::CoverageMap>>;
  static MeshAndMap build(common::TriangleMesh mesh, const frames::CoverageConfig& config) {
    auto m = std::make_shared<const common::TriangleMesh>(std::move(mesh));
    return {m, m->triangles.empty() ? nullptr
                                    : std::make_shared<const frames::CoverageMap>(*m, config)};
  }

  void useMesh(MeshAndMap built) {
    pipeline_.setMesh(nullptr);
    std::tie(mesh_, map_) = std::move(built);  // a coverage under way keeps its own
    if (map_) pipeline_.setMesh(&map_->rayQuery());
    ++mesh_version_;
    ROS_INFO_ONCE("image_footprints: mesh of %zu triangles", mesh_->triangles.size());
  }

  // The newest mesh waits for the worker (the images go on with the last one).
  void meshMsg(const shape_msgs::Mesh::ConstPtr& msg) {
    try {
      pending_mesh_ = conversions::fromShapeMsg(*msg);
    } catch (const std::exception& e) {
      skip(&bad_meshes_, std::string("mesh refused: ") + e.what());
    }
  }

  void cameraInfo(const sensor_msgs::CameraInfo::ConstPtr& msg) {
    try {
      camera_ = conversions::fromMsg(*msg);
    } catch (const std::exception& e) {
      skip(&bad_camera_info_, std::string("camera_info refused: ") + e.what());
    }
  }

  // Without a mesh: the sweep's valid points in world_frame, each with tf at its
  // own time (tsdf::sweepInWorld, one lookup per column); the last few kept.
  void sweep(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    if (map_) return;
    restartAfterTimeJump();
    Points points;
    std::string error;
    try {
      const common::PointCloud cloud = conversions::fromMsg(*msg);
      double span = 0.0;
      for (const double t : cloud.time) span = std::max(span, t);
      // Waits (tf_timeout) for the pose at the sweep's last point.
      if (!pose(cloud.frame_id, msg->header.stamp + ros::Duration(span), &error)) {
        return skip(&sweeps_no_tf_, "sweep skipped: no tf (" + error + ")");
      }
      const auto world_T_sensor = [&](double t) {
        return tf2::transformToEigen(
            buffer_.lookupTransform(config_.world_frame, cloud.frame_id, ros::Time(t)));
      };
      for (const tsdf::WorldReturn& r : tsdf::sweepInWorld(cloud, world_T_sensor, 0.0f, 1e9f)) {
        points.push_back(r.point);
      }
    } catch (const tf2::TransformException& e) {
      return skip(&sweeps_no_tf_, std::string("sweep skipped: no tf (") + e.what() + ")");
    } catch (const std::exception& e) {
      return skip(&sweeps_malformed_, std::string("sweep skipped: ") + e.what());
    }
    sweeps_.emplace_back(msg->header.stamp.toSec(), std::move(points));
    if (sweeps_.size() > 4) sweeps_.pop_front();
    ++sweeps_placed_;
  }

  const Points* closestSweep(double stamp) const {
    const Points* best = nullptr;
    double gap = config_.max_sweep_age;
    for (const auto& [t, points] : sweeps_) {
      if (std::abs(t - stamp) <= gap) gap = std::abs(t - stamp), best = &points;
    }
    return best;
  }

  size_t skippedByPipeline() const {
    const frames::FootprintPipeline::Counters& c = pipeline_.counters();
    return c.skipped_bad_pose + c.skipped_bad_camera + c.skipped_no_depth + c.skipped_mesh_missed +
           c.skipped_no_lidar_points;
  }

  void image(const sensor_msgs::Image::ConstPtr& msg) {
    ++received_;
    restartAfterTimeJump();
    const double stamp = msg->header.stamp.toSec();
    recent_.emplace_back(stamp, msg);
    while (recent_.front().first < stamp - config_.footprints.report_window - 1)
      recent_.pop_front();
    if (!camera_) return skip(&no_camera_info_, "image skipped: no camera_info yet");
    std::string error;
    const std::optional<Eigen::Isometry3d> world_T_camera =
        pose(msg->header.frame_id, msg->header.stamp, &error);
    if (!world_T_camera) {
      return skip(&no_tf_, "image skipped: no transform " + config_.world_frame + " <- '" +
                               msg->header.frame_id + "' at " + std::to_string(stamp) + " (" +
                               error + ")");
    }
    frames::FootprintImage in;
    in.stamp = stamp;
    in.hull_T_camera = *world_T_camera;
    in.camera = *camera_;
    in.image_file = conversions::footprintImageName(msg->header.stamp);
    const size_t skipped = skippedByPipeline();
    const frames::FootprintPipeline::Outcome o =
        pipeline_.addImage(in, map_ ? nullptr : closestSweep(stamp));
    if (skippedByPipeline() > skipped) {
      const char* name = frames::failureName(o.failure);
      skip(nullptr, std::string("image skipped: ") + name, name);
    }
    if (o.kept) keep(*o.footprint, *msg);
  }

  void report(const hull_modelling::DefectReport::ConstPtr& msg) {
    const frames::FootprintPipeline::Outcome o =
        pipeline_.addReport({msg->header.stamp.toSec(), msg->score, msg->label});
    if (!o.kept) return;
    for (const auto& [stamp, image] : recent_) {
      if (stamp == o.footprint->stamp && !pngs_.count(o.footprint->image_file)) {
        keep(*o.footprint, *image);
        return;
      }
    }
    publishFootprint(*o.footprint);
  }

  // A footprint kept now: its image, its markers, a coverage to come.
  void keep(const frames::Footprint& f, const sensor_msgs::Image& msg) {
    try {
      pngs_[f.image_file] = conversions::pngFromMsg(msg);
    } catch (const std::exception& e) {
      skip(&unsaved_images_, std::string("image kept but not saved: ") + e.what());
    }
    ++footprints_version_;
    publishFootprint(f);
  }

  void publishFootprint(const frames::Footprint& f) {
    visualization_msgs::MarkerArray a;
    conversions::appendFootprintMarkers(f, config_.world_frame, config_.marker_size, &a);
    markers_pub_.publish(a);
  }

  visualization_msgs::MarkerArray all() const {
    visualization_msgs::MarkerArray a;
    for (const frames::Footprint& f : pipeline_.footprints())
      conversions::appendFootprintMarkers(f, config_.world_frame, config_.marker_size, &a);
    return a;
  }

  std::optional<frames::CoverageResult> coverage() const {
    if (!map_ || !camera_) return std::nullopt;
    return map_->compute(frames::coverageViews(pipeline_.footprints(), *camera_));
  }

  // In a worker, so that a large mesh never holds up the images, one job at a
  // time: the BVH of a new mesh (used from the next tick on), else the coverage
  // of the footprints now when they or the mesh changed.
  void tick() {
    if (computing_) return;
    if (worker_.joinable()) worker_.join();
    if (built_) useMesh(std::move(*built_)), built_.reset();
    const std::array<size_t, 2> versions{{footprints_version_, mesh_version_}};
    if (pending_mesh_) {
      work([this, mesh = std::move(*pending_mesh_)]() mutable {
        built_ = build(std::move(mesh), config_.coverage);
      });
      pending_mesh_.reset();
    } else if (map_ && camera_ && versions != covered_) {
      covered_ = versions;
      work([this, map = map_, mesh = mesh_,
            views = frames::coverageViews(pipeline_.footprints(), *camera_)] {
        const frames::CoverageResult r = map->compute(views);
        visualization_msgs::Marker m = conversions::coverageMarker(*mesh, r, config_.world_frame);
        m.header.stamp = ros::Time::now();
        coverage_pub_.publish(m);
        std_msgs::Float64 share;
        share.data = r.coveredShare();
        share_pub_.publish(share);
        std::lock_guard<std::mutex> lock(coverage_mutex_);
        coverage_ = r;
      });
    }
  }

  template <typename Job>
  void work(Job job) {
    computing_ = true;
    worker_ = std::thread([this, job = std::move(job)]() mutable {
      try {
        job();
      } catch (const std::exception& e) {
        ROS_ERROR("image_footprints: %s", e.what());
      }
      computing_ = false;
    });
  }

  bool save(SaveFile::Request& req, SaveFile::Response& res) {
    const std::string dir = req.path.empty() ? config_.save_directory : req.path;
    return nodes::answerSaveFile("image_footprints", "saving the footprints to", dir, res, [&] {
      std::filesystem::create_directories(dir + "/images");
      const std::vector<frames::Footprint>& footprints = pipeline_.footprints();
      frames::writeFootprintsCsv(dir + "/footprints.csv", footprints);
      frames::writeFootprintsJson(dir + "/footprints.json", footprints, pipeline_.counters(),
                                  config_.world_frame);
      size_t images = 0;
      for (const frames::Footprint& f : footprints) {
        const auto png = pngs_.find(f.image_file);
        if (png != pngs_.end())
          conversions::writePng(dir + "/" + f.image_file, png->second), ++images;
      }
      std::string message = std::to_string(footprints.size()) + " footprints and " +
                            std::to_string(images) + " images written to " + dir;
      if (const std::optional<frames::CoverageResult> r = coverage()) {
        frames::writeCoveragePly(dir + "/coverage.ply", *mesh_, *r);
        frames::writeCoverageJson(dir + "/coverage.json", *r, config_.coverage);
        message += ", coverage.ply (" + std::to_string(100 * r->coveredShare()) + " % covered)";
      }
      return message;
    });
  }

  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& s) {
    const frames::FootprintPipeline::Counters& c = pipeline_.counters();
    const frames::ImageSelector::Counters& r = pipeline_.selector().counters();
    size_t defects = 0;
    for (const frames::Footprint& f : pipeline_.footprints()) defects += f.defect;
    if (!camera_) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, "no camera_info yet");
    } else if (skips_ > reported_skips_) {
      s.summary(diagnostic_msgs::DiagnosticStatus::WARN, last_skip_);
    } else {
      s.summary(diagnostic_msgs::DiagnosticStatus::OK, map_ ? "on the mesh" : "on LiDAR");
    }
    const std::vector<std::pair<const char*, size_t>> counts = {
        {"received", received_},
        {"skipped_no_camera_info", no_camera_info_},
        {"skipped_no_tf", no_tf_},
        {"skipped_no_lidar_points", c.skipped_no_lidar_points},
        {"skipped_no_depth", c.skipped_no_depth},
        {"skipped_mesh_missed", c.skipped_mesh_missed},
        {"skipped_bad_pose", c.skipped_bad_pose + c.skipped_bad_camera},
        {"skipped_not_kept", c.skipped_not_kept},
        {"footprints", c.footprints},
        {"with_mesh", c.with_mesh},
        {"with_lidar", c.with_lidar},
        {"defects", defects},
        {"selected_by_report", r.selected_by_report},
        {"reports", r.reports},
        {"reports_too_late", r.reports_too_late},
        {"reports_unmatched", r.reports_unmatched},
        {"reports_invalid", r.reports_invalid},
        {"images_unsaved", unsaved_images_},
        {"sweeps", sweeps_placed_},
        {"sweeps_no_tf", sweeps_no_tf_},
        {"sweeps_malformed", sweeps_malformed_},
        {"bad_camera_info", bad_camera_info_},
        {"bad_meshes", bad_meshes_},
        {"mesh_triangles", mesh_->triangles.size()}};
    for (const auto& [key, value] : counts) s.add(key, value);
    {
      std::lock_guard<std::mutex> lock(coverage_mutex_);
      s.add("covered_share", coverage_ ? coverage_->coveredShare() : 0.0);
      s.add("resolved_share", coverage_ ? coverage_->resolvedShare() : 0.0);
    }
    s.add("last_skip", last_skip_);
    reported_skips_ = skips_;
  }

  const nodes::ImageFootprintsNodeConfig config_;
  frames::FootprintPipeline pipeline_;
  tf2_ros::Buffer buffer_;
  std::unique_ptr<tf2_ros::TransformListener> listener_;
  ros::Time last_now_;
  std::optional<frames::CameraModel> camera_;
  std::shared_ptr<const common::TriangleMesh> mesh_ =
      std::make_shared<const common::TriangleMesh>();
  std::shared_ptr<const frames::CoverageMap> map_;    ///< and the ray query of the footprints
  std::mutex coverage_mutex_;                         ///< coverage_, written by the worker
  std::optional<frames::CoverageResult> coverage_;    ///< the last one published
  std::optional<common::TriangleMesh> pending_mesh_;  ///< the newest from `mesh`
  std::optional<MeshAndMap> built_;                   ///< by the worker, for the next tick
  std::thread worker_;  ///< builds a mesh's map or computes and publishes a coverage
  std::atomic<bool> computing_{false};
  std::deque<std::pair<double, Points>> sweeps_;                        ///< in world_frame
  std::deque<std::pair<double, sensor_msgs::Image::ConstPtr>> recent_;  ///< for late reports
  std::map<std::string, std::vector<uint8_t>> pngs_;                    ///< by image file
  size_t footprints_version_ = 0, mesh_version_ = 0;
  std::array<size_t, 2> covered_{{0, 0}};  ///< the versions of coverage_
  ros::Publisher markers_pub_, coverage_pub_, share_pub_;
  std::vector<ros::Subscriber> subs_;
  ros::ServiceServer save_srv_;
  std::vector<ros::WallTimer> timers_;
  diagnostic_updater::Updater updater_;
  // Every callback and timer runs on the one spinner thread.
  size_t received_ = 0, no_camera_info_ = 0, no_tf_ = 0, unsaved_images_ = 0, sweeps_placed_ = 0,
         sweeps_no_tf_ = 0, sweeps_malformed_ = 0, bad_camera_info_ = 0, bad_meshes_ = 0;
  size_t skips_ = 0, reported_skips_ = 0;
  std::map<const void*, double> warned_;  ///< wall time of the last warning, by reason
  std::string last_skip_;                 ///< why the last input was skipped
};

}  // namespace
}  // namespace hull_modelling

int main(int argc, char** argv) {
  ros::init(argc, argv, "image_footprints");
  ros::NodeHandle nh, pnh("~");
  try {
    hull_modelling::ImageFootprintsNode node(nh, pnh,
                                             hull_modelling::nodes::readImageFootprintsConfig(pnh));
    ros::spin();
  } catch (const std::exception& e) {
    ROS_FATAL("image_footprints: %s", e.what());
    return 1;
  }
  return 0;
}
