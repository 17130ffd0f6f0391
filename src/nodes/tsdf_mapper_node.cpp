// tsdf_mapper: fuses the LiDAR sweeps of `points` into a TSDF (tsdf::TsdfLayer,
// tsdf::TsdfIntegrator) in `world_frame` and meshes it incrementally
// (tsdf::MeshIntegrator). The sensor pose comes from tf (world_frame <- the
// cloud's frame), looked up at several times across each sweep to deskew it.
//
// Before it is integrated, each sweep is aligned to the map by ICP against the
// TSDF (tsdf::integrateWithIcp); the correction accumulates (world_frame as the
// map sees it <- world_frame as tf gives it) and the corrected pose of
// base_frame goes out on ~corrected_odom and as the tf world_frame ->
// corrected_frame. The ESDF (tsdf::EsdfIntegrator) follows the TSDF every
// esdf_period s; a horizontal slice of it goes out on ~esdf_slice.
//
// Outputs: ~mesh_markers (visualization_msgs/MarkerArray, one TRIANGLE_LIST per
// block, only the blocks that changed; a new subscriber is sent every block),
// ~mesh (shape_msgs/Mesh, the whole mesh in world_frame, while subscribed),
// ~esdf_slice (sensor_msgs/PointCloud2, voxel centres with the distance as
// intensity), all latched, and the status on /diagnostics. Services:
// ~generate_mesh, ~generate_esdf and ~reset (std_srvs/Empty), ~save_mesh (PLY),
// ~save_map and ~load_map (the TSDF) (all three SaveFile).
//
// Sweeps are integrated in a worker thread with a one-deep queue: a sweep that
// arrives while another is waiting replaces it, and the one replaced is counted
// as dropped. Sweeps without tf within tf_timeout and malformed sweeps are
// skipped, counted and reported with a throttled warning. The mesh and the ESDF
// are made in a second thread from a snapshot of the TSDF whose blocks share
// their voxels with the map (copy-on-write, tsdf::TsdfLayer::shareBlock): taking
// it costs integration a pointer copy per block, and only the blocks integration
// writes while the mesh or the ESDF is being made are held twice. Between these
// updates the snapshot holds no voxels.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <shape_msgs/Mesh.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/common/work_slot.h"
#include "hull_modelling/mesh/refine.h"
#include "hull_modelling/ros/mesh_conversions.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/ros/save_file.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/esdf.h"
#include "hull_modelling/tsdf/icp.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/io.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"

using namespace hull_modelling;

namespace {

struct NodeConfig {
  float voxel_size = 0.15f;  ///< m
  int voxels_per_side = 16;
  tsdf::IntegratorConfig integrator = tsdf::IntegratorConfig::forLidar();
  tsdf::MesherConfig mesher = tsdf::MesherConfig::forLidar();
  tsdf::TsdfIcpConfig icp;
  tsdf::EsdfConfig esdf;
  /// The map's frame: `hull` (marker-anchored, moves with the vessel) so that
  /// tides and waves do not smear the model and it lines up with the other maps.
  std::string world_frame = "hull";
  std::string base_frame;            ///< default "<robot>/base_link": the pose on ~corrected_odom
  std::string odom_frame;            ///< default "<robot>/odom": holds the take-off point
  std::string corrected_frame;       ///< default "<robot>/base_link_corrected"
  bool publish_corrected_tf = true;  ///< world_frame -> corrected_frame on tf
  bool esdf_enabled = true;
  double esdf_period = 1.0;        ///< s (wall) between ESDF updates; 0: on ~generate_esdf only
  float esdf_slice_height = 1.0f;  ///< z of ~esdf_slice in world_frame, m
  /// height_threshold and takeoff_radius count from the sensor at the first
  /// sweep received (the take-off point, kept in odom_frame until world_frame
  /// exists), as in offline_model; false: from z = 0 of world_frame.
  bool height_from_first_sweep = true;
  bool deskew = true;
  int deskew_samples = 3;              ///< poses looked up across a sweep (>= 2)
  double tf_timeout = 0.2;             ///< s to wait for the pose at the end of a sweep
  double mesh_period = 1.0;            ///< s (wall) between mesh updates; 0: on ~generate_mesh only
  float mesh_alpha = 1.0f;             ///< opacity of the mesh markers
  std::string colour_mode = "height";  ///< fused | intensity | height | none
  /// ~save_mesh writes the mesh refined by mesh::refineMesh with `refine`.
  bool refine_saved_mesh = true;
  mesh::RefineConfig refine;
  std::string refine_smoothing = mesh::toString(mesh::RefineConfig().smoothing);
  std::string refine_color_mode = mesh::toString(mesh::RefineConfig().color_mode);
  std::string refine_color_map = mesh::toString(mesh::RefineConfig().color_map);
  double status_period = 1.0;   ///< s (wall) between /diagnostics messages at most
  double stats_period = 10.0;   ///< s (wall) between statistics lines; 0: none
  double warning_period = 5.0;  ///< s between repeats of a throttled warning
};

bool parseColourMode(const std::string& name, tsdf::MeshColourMode* mode) {
  if (name == "fused") {
    *mode = tsdf::MeshColourMode::kFused;
  } else if (name == "intensity") {
    *mode = tsdf::MeshColourMode::kIntensity;
  } else if (name == "height") {
    *mode = tsdf::MeshColourMode::kHeight;
  } else if (name == "none") {
    *mode = tsdf::MeshColourMode::kNone;
  } else {
    return false;
  }
  return true;
}

NodeConfig readConfig(const ros::NodeHandle& nh) {
  NodeConfig c;
  std::string robot = "mav";
  nh.param("robot", robot, robot);
  nh.param("world_frame", c.world_frame, c.world_frame);
  nh.param("base_frame", c.base_frame, robot + "/base_link");
  nh.param("odom_frame", c.odom_frame, robot + "/odom");
  nh.param("corrected_frame", c.corrected_frame, robot + "/base_link_corrected");
  nh.param("publish_corrected_tf", c.publish_corrected_tf, c.publish_corrected_tf);
  nh.param("voxel_size", c.voxel_size, c.voxel_size);
  nh.param("voxels_per_side", c.voxels_per_side, c.voxels_per_side);
  nh.param("height_from_first_sweep", c.height_from_first_sweep, c.height_from_first_sweep);
  nh.param("deskew", c.deskew, c.deskew);
  nh.param("deskew_samples", c.deskew_samples, c.deskew_samples);
  nh.param("tf_timeout", c.tf_timeout, c.tf_timeout);
  nh.param("mesh_period", c.mesh_period, c.mesh_period);
  nh.param("mesh_alpha", c.mesh_alpha, c.mesh_alpha);
  nh.param("status_period", c.status_period, c.status_period);
  nh.param("stats_period", c.stats_period, c.stats_period);
  nh.param("warning_period", c.warning_period, c.warning_period);

  nh.param("icp_enabled", c.icp.enabled, c.icp.enabled);
  tsdf::IntegratorConfig& i = c.integrator;
  nh.param("truncation_voxels", i.truncation_voxels, i.truncation_voxels);
  nh.param("behind_truncation_voxels", i.behind_truncation_voxels, i.behind_truncation_voxels);
  nh.param("max_range", i.max_range, i.max_range);
  nh.param("robot_radius", i.robot_radius, i.robot_radius);
  nh.param("height_threshold", i.height_threshold, i.height_threshold);
  nh.param("takeoff_radius", i.takeoff_radius, i.takeoff_radius);
  nh.param("max_weight", i.max_weight, i.max_weight);
  nh.param("weight_min_range", i.weight_min_range, i.weight_min_range);
  nh.param("weight_drop_off", i.weight_drop_off, i.weight_drop_off);
  nh.param("normal_distance", i.normal_distance, i.normal_distance);
  nh.param("normal_max_range_jump", i.normal_max_range_jump, i.normal_max_range_jump);
  nh.param("normal_min_cos_incidence", i.normal_min_cos_incidence, i.normal_min_cos_incidence);
  nh.param("normal_max_off_plane_voxels", i.normal_max_off_plane_voxels,
           i.normal_max_off_plane_voxels);
  nh.param("normal_footprint", i.normal_footprint, i.normal_footprint);
  nh.param("footprint_max_voxels", i.footprint_max_voxels, i.footprint_max_voxels);
  nh.param("carve_free_space", i.carve_free_space, i.carve_free_space);
  nh.param("integrator_threads", i.threads, i.threads);

  tsdf::MesherConfig& m = c.mesher;
  nh.param("mesh_min_weight", m.min_weight, m.min_weight);
  nh.param("mesh_max_crossing_jump_voxels", m.max_crossing_jump_voxels, m.max_crossing_jump_voxels);
  nh.param("colour_mode", c.colour_mode, c.colour_mode);
  nh.param("intensity_min", m.intensity_min, m.intensity_min);
  nh.param("intensity_max", m.intensity_max, m.intensity_max);
  nh.param("height_min", m.height_min, m.height_min);
  nh.param("height_max", m.height_max, m.height_max);
  nh.param("mesher_threads", m.num_threads, m.num_threads);

  tsdf::TsdfIcpConfig& p = c.icp;  // icp_enabled is read above
  nh.param("icp_min_map_sweeps", p.min_map_sweeps, p.min_map_sweeps);
  nh.param("icp_iterations", p.iterations, p.iterations);
  nh.param("icp_max_points", p.max_points, p.max_points);
  nh.param("icp_min_range", p.min_range, p.min_range);
  nh.param("icp_max_range", p.max_range, p.max_range);
  nh.param("icp_min_weight", p.min_weight, p.min_weight);
  nh.param("icp_max_correspondence_distance", p.max_correspondence_distance,
           p.max_correspondence_distance);
  nh.param("icp_robust_scale", p.robust_scale, p.robust_scale);
  nh.param("icp_min_points", p.min_points, p.min_points);
  nh.param("icp_min_inlier_fraction", p.min_inlier_fraction, p.min_inlier_fraction);
  nh.param("icp_min_observability", p.min_observability, p.min_observability);
  nh.param("icp_min_constrained_directions", p.min_constrained_directions,
           p.min_constrained_directions);
  nh.param("icp_max_translation_step", p.max_translation_step, p.max_translation_step);
  nh.param("icp_max_rotation_step", p.max_rotation_step, p.max_rotation_step);
  nh.param("icp_convergence_translation", p.convergence_translation, p.convergence_translation);
  nh.param("icp_convergence_rotation", p.convergence_rotation, p.convergence_rotation);
  nh.param("icp_threads", p.threads, p.threads);

  tsdf::EsdfConfig& e = c.esdf;
  nh.param("esdf_enabled", c.esdf_enabled, c.esdf_enabled);
  nh.param("esdf_period", c.esdf_period, c.esdf_period);
  nh.param("esdf_slice_height", c.esdf_slice_height, c.esdf_slice_height);
  nh.param("esdf_max_distance", e.max_distance, e.max_distance);
  nh.param("esdf_min_weight", e.min_weight, e.min_weight);
  nh.param("esdf_fixed_band_voxels", e.fixed_band_voxels, e.fixed_band_voxels);
  nh.param("esdf_site_tolerance_voxels", e.site_tolerance_voxels, e.site_tolerance_voxels);
  nh.param("esdf_full_update_fraction", e.full_update_fraction, e.full_update_fraction);

  // The options of refine_mesh, prefixed refine_.
  mesh::RefineConfig& r = c.refine;
  nh.param("refine_saved_mesh", c.refine_saved_mesh, c.refine_saved_mesh);
  nh.param("refine_remove_small_components", r.remove_small_components, r.remove_small_components);
  nh.param("refine_min_component_area_fraction", r.min_component_area_fraction,
           r.min_component_area_fraction);
  nh.param("refine_min_component_triangles", r.min_component_triangles, r.min_component_triangles);
  nh.param("refine_fill_holes", r.fill_holes, r.fill_holes);
  nh.param("refine_max_hole_perimeter", r.max_hole_perimeter, r.max_hole_perimeter);
  nh.param("refine_fair_holes", r.fair_holes, r.fair_holes);
  nh.param("refine_smoothing", c.refine_smoothing, c.refine_smoothing);
  nh.param("refine_smoothing_iterations", r.smoothing_iterations, r.smoothing_iterations);
  nh.param("refine_taubin_lambda", r.taubin_lambda, r.taubin_lambda);
  nh.param("refine_taubin_mu", r.taubin_mu, r.taubin_mu);
  nh.param("refine_smooth_border", r.smooth_border, r.smooth_border);
  nh.param("refine_color_mode", c.refine_color_mode, c.refine_color_mode);
  nh.param("refine_color_map", c.refine_color_map, c.refine_color_map);
  nh.param("refine_color_min", r.color_min, r.color_min);
  nh.param("refine_color_max", r.color_max, r.color_max);
  return c;
}

/// The first parameter that cannot work, or an empty string; sets the colour mode.
std::string checkConfig(NodeConfig* c) {
  if (c->world_frame.empty() || c->base_frame.empty() || c->corrected_frame.empty())
    return "world_frame, base_frame and corrected_frame must be set";
  if (c->corrected_frame == c->world_frame || c->corrected_frame == c->base_frame)
    return "corrected_frame must differ from world_frame and base_frame";
  if (!(c->voxel_size > 0) || c->voxels_per_side < 2)
    return "need voxel_size > 0 and voxels_per_side >= 2";
  if (!parseColourMode(c->colour_mode, &c->mesher.colour_mode))
    return "colour_mode must be fused, intensity, height or none, not '" + c->colour_mode + "'";
  if (c->deskew_samples < 2) return "deskew_samples must be at least 2";
  if (!(c->tf_timeout >= 0) || !(c->mesh_period >= 0) || !(c->esdf_period >= 0))
    return "tf_timeout, mesh_period and esdf_period must be >= 0";
  if (!std::isfinite(c->esdf_slice_height)) return "esdf_slice_height must be a number";
  if (c->mesher.num_threads < 0) return "mesher_threads must be >= 0";
  try {
    c->refine.smoothing = mesh::parseSmoothingMethod(c->refine_smoothing);
    c->refine.color_mode = mesh::parseColourMode(c->refine_color_mode);
    c->refine.color_map = mesh::parseColourMap(c->refine_color_map);
    if (c->refine.color_mode == mesh::ColourMode::kDistance) {
      return "refine_color_mode distance needs a reference: use refine_mesh offline";
    }
    mesh::validateConfig(c->refine);
  } catch (const std::exception& e) {
    return std::string("refine_*: ") + e.what();
  }
  try {
    // The core's own checks (truncation, ranges, weights, threads, ...).
    tsdf::TsdfLayer layer(c->voxel_size, c->voxels_per_side);
    tsdf::TsdfIntegrator integrator(&layer, c->integrator);
    tsdf::MeshIntegrator mesher(&layer, c->mesher);
    tsdf::TsdfIcp icp(layer, c->icp);
    tsdf::EsdfLayer esdf_layer(layer);
    tsdf::EsdfIntegrator esdf(&layer, &esdf_layer, c->esdf);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

class TsdfMapperNode {
 public:
  TsdfMapperNode(ros::NodeHandle nh, ros::NodeHandle pnh, NodeConfig config)
      : nh_(nh),
        pnh_(pnh),
        config_(std::move(config)),
        layer_(std::make_unique<tsdf::TsdfLayer>(config_.voxel_size, config_.voxels_per_side)),
        mirror_(std::make_unique<tsdf::TsdfLayer>(config_.voxel_size, config_.voxels_per_side)),
        mesher_(std::make_unique<tsdf::MeshIntegrator>(mirror_.get(), config_.mesher)) {
    resetMirrorLocked(*layer_);
    if (config_.icp.enabled) icp_ = std::make_unique<tsdf::TsdfIcp>(*layer_, config_.icp);
    if (config_.esdf_enabled) makeEsdf();
    tf_buffer_ = std::make_unique<tf2_ros::Buffer>();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);
    colour_ = conversions::colourRgba(0.8f, 0.8f, 0.8f, config_.mesh_alpha);
    markers_pub_ = pnh_.advertise<visualization_msgs::MarkerArray>(
        "mesh_markers", 100,
        [this](const ros::SingleSubscriberPublisher& p) {
          std::lock_guard<std::mutex> lock(output_mutex_);
          p.publish(allMarkersLocked(ros::Time::now()));
        },
        ros::SubscriberStatusCallback(), ros::VoidConstPtr(), true);
    mesh_pub_ = pnh_.advertise<shape_msgs::Mesh>(
        "mesh", 1,
        [this](const ros::SingleSubscriberPublisher& p) {
          std::lock_guard<std::mutex> lock(output_mutex_);
          p.publish(wholeMeshLocked());
        },
        ros::SubscriberStatusCallback(), ros::VoidConstPtr(), true);
    if (config_.icp.enabled) {
      odom_pub_ = pnh_.advertise<nav_msgs::Odometry>("corrected_odom", 10);
    }
    if (esdf_) {
      esdf_pub_ = pnh_.advertise<sensor_msgs::PointCloud2>("esdf_slice", 1, true);
      services_.push_back(
          pnh_.advertiseService("generate_esdf", &TsdfMapperNode::generateEsdf, this));
    }
    status_pub_ = nh_.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
    services_.push_back(
        pnh_.advertiseService("generate_mesh", &TsdfMapperNode::generateMesh, this));
    services_.push_back(pnh_.advertiseService("save_mesh", &TsdfMapperNode::saveMesh, this));
    services_.push_back(pnh_.advertiseService("save_map", &TsdfMapperNode::saveMap, this));
    services_.push_back(pnh_.advertiseService("load_map", &TsdfMapperNode::loadMap, this));
    services_.push_back(pnh_.advertiseService("reset", &TsdfMapperNode::reset, this));
    worker_ = std::thread([this] { workLoop(); });
    output_thread_ = std::thread([this] { outputLoop(); });
    // The callback only hands the sweep over, so this queue stays short; the
    // sweeps dropped are those replaced in the worker's slot, and counted.
    sub_ = nh_.subscribe("points", 5, &TsdfMapperNode::pointsCallback, this);
    if (config_.stats_period > 0) {
      stats_timer_ = nh_.createWallTimer(ros::WallDuration(config_.stats_period),
                                         [this](const ros::WallTimerEvent&) { logStats(); });
    }
    ROS_INFO("tsdf_mapper: sweeps on %s fused in '%s' at %.3f m voxels (%d per block side)%s%s%s",
             sub_.getTopic().c_str(), config_.world_frame.c_str(), config_.voxel_size,
             config_.voxels_per_side, config_.deskew ? ", deskewed" : "",
             icp_ ? ", aligned by ICP" : "", esdf_ ? ", with an ESDF" : "");
  }

  ~TsdfMapperNode() {
    slot_.close();
    {
      std::lock_guard<std::mutex> lock(stop_mutex_);
      stop_ = true;
    }
    stop_cv_.notify_all();
    if (worker_.joinable()) worker_.join();
    if (output_thread_.joinable()) output_thread_.join();
  }

 private:
  // Hands the sweep to the worker; a sweep still waiting there is dropped.
  void pointsCallback(const sensor_msgs::PointCloud2::ConstPtr& msg) {
    ++received_;
    slot_.put(msg);
  }

  void workLoop() {
    while (const std::optional<sensor_msgs::PointCloud2::ConstPtr> taken = slot_.take()) {
      const sensor_msgs::PointCloud2::ConstPtr& msg = *taken;
      try {
        processSweep(*msg);
      } catch (const std::exception& e) {
        ++failed_;
        ROS_WARN_THROTTLE(config_.warning_period, "tsdf_mapper: sweep at %.3f failed: %s",
                          msg->header.stamp.toSec(), e.what());
      }
      ++handled_;
      publishStatus(false);
    }
  }

  // Updates and publishes the mesh every mesh_period and the ESDF every esdf_period.
  void outputLoop() {
    const bool mesh_timed = config_.mesh_period > 0;
    const bool esdf_timed = esdf_ && config_.esdf_period > 0;
    Clock::time_point next_mesh = Clock::now(), next_esdf = Clock::now();
    while (true) {
      {
        std::unique_lock<std::mutex> lock(stop_mutex_);
        const auto stopping = [this] { return stop_; };
        if (mesh_timed || esdf_timed) {
          const Clock::time_point due = !esdf_timed   ? next_mesh
                                        : !mesh_timed ? next_esdf
                                                      : std::min(next_mesh, next_esdf);
          stop_cv_.wait_until(lock, due, stopping);
        } else {
          stop_cv_.wait(lock, stopping);
        }
        if (stop_) return;
      }
      try {
        if (mesh_timed && Clock::now() >= next_mesh) {
          publishMeshUpdate(false);
          next_mesh = Clock::now() + period(config_.mesh_period);
        }
        if (esdf_timed && Clock::now() >= next_esdf) {
          publishEsdf(false);
          next_esdf = Clock::now() + period(config_.esdf_period);
        }
      } catch (const std::exception& e) {
        ROS_WARN_THROTTLE(config_.warning_period, "tsdf_mapper: mesh or ESDF update failed: %s",
                          e.what());
      }
    }
  }

  // Makes mirror_ a snapshot of layer_: every block shares the voxels of
  // layer_'s (until the integrator writes to it, which copies it), and the
  // blocks changed since the last snapshot are flagged for the mesher and the
  // ESDF. Both core_mutex_ and output_mutex_ held.
  void takeSnapshotLocked() {
    const std::vector<tsdf::Index3> changed = layer_->updatedBlocks();
    for (const tsdf::Index3& b : layer_->blockIndices()) mirror_->shareBlock(*layer_->block(b));
    for (const tsdf::Index3& b : changed) mirror_->block(b)->markUpdated();
    layer_->clearUpdated();
    blocks_ = layer_->blockCount();
  }

  // Lets go of layer_'s voxels (the blocks of mirror_ keep their flags and
  // share one empty block), so that integration copies nothing until the next
  // snapshot; output_mutex_ held.
  void releaseSnapshotLocked() {
    // Blocks the integrator wrote (and copied) while the snapshot was held.
    peak_held_twice_ =
        std::max(peak_held_twice_.load(), mirror_->blockCount() - mirror_->sharedBlockCount());
    for (const tsdf::Index3& b : mirror_->blockIndices()) {
      mirror_->block(b)->shareVoxelsOf(*empty_block_);
    }
  }

  // output_mutex_ held while it lives, and mirror_ a snapshot of layer_ until
  // release().
  struct SnapshotLock {
    TsdfMapperNode* node;
    std::unique_lock<std::mutex> output;
    bool held = true;
    void release() {
      if (held) node->releaseSnapshotLocked();
      held = false;
    }
    ~SnapshotLock() { release(); }
  };

  // Takes core_mutex_ just for the snapshot; output_mutex_ stays held.
  SnapshotLock lockSnapshot() {
    std::unique_lock<std::mutex> core(core_mutex_);
    std::unique_lock<std::mutex> output(output_mutex_);
    takeSnapshotLocked();
    return SnapshotLock{this, std::move(output)};
  }

  // An empty mirror_ for `geometry`; output_mutex_ held or no other thread yet.
  void resetMirrorLocked(const tsdf::TsdfLayer& geometry) {
    *mirror_ = tsdf::TsdfLayer(geometry.voxelSize(), geometry.voxelsPerSide());
    empty_block_ = std::make_unique<tsdf::Block>(tsdf::Index3::Zero(), geometry.voxelsPerSide(),
                                                 geometry.voxelSize());
  }

  using Clock = std::chrono::steady_clock;
  static Clock::duration period(double seconds) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  }

  // The ESDF layer and integrator for the geometry of mirror_; output_mutex_ held
  // or no other thread yet.
  void makeEsdf() {
    esdf_.reset();
    esdf_layer_ = std::make_unique<tsdf::EsdfLayer>(*mirror_);
    esdf_ = std::make_unique<tsdf::EsdfIntegrator>(mirror_.get(), esdf_layer_.get(), config_.esdf);
  }

  // A bag that loops (or a clock that jumps back) leaves tf data from the future
  // in the buffer: start tf afresh. A new listener receives the latched static
  // transforms again, which clearing the buffer removes.
  void restartTf(const std::string& why) {
    ++time_jumps_;
    ROS_WARN("tsdf_mapper: %s (bag looped?): tf buffer cleared; the map is kept", why.c_str());
    tf_listener_.reset();
    tf_buffer_->clear();
    tf_listener_ = std::make_unique<tf2_ros::TransformListener>(*tf_buffer_);
    std::lock_guard<std::mutex> lock(core_mutex_);
    // The flight starts again: wait for the height threshold again; the
    // odometry starts again, so does its correction.
    integrator_.reset();
    has_height_reference_ = false;
    takeoff_in_odom_.reset();
    correction_.reset();
  }

  void skip(std::atomic<size_t>* counter, const std::string& what) {
    ++*counter;
    ROS_WARN_THROTTLE(config_.warning_period, "tsdf_mapper: %s", what.c_str());
  }

  void processSweep(const sensor_msgs::PointCloud2& msg) {
    const double stamp = msg.header.stamp.toSec();
    common::PointCloud sweep;
    try {
      sweep = conversions::fromMsg(msg);
    } catch (const std::exception& e) {
      skip(&skipped_malformed_, std::string("malformed sweep skipped: ") + e.what());
      return;
    }
    if (msg.header.frame_id.empty()) {
      skip(&skipped_malformed_, "sweep without frame_id skipped");
      return;
    }
    if (sweep.countValid() == 0) {
      skip(&skipped_malformed_, "sweep without a valid point skipped");
      return;
    }
    const ros::Time now = ros::Time::now();
    if (has_last_stamp_ && stamp < last_stamp_) {
      restartTf("sweep stamps went back by " + std::to_string(last_stamp_ - stamp) + " s");
    } else if (now < last_now_) {
      restartTf("time went back by " + std::to_string((last_now_ - now).toSec()) + " s");
    }
    last_stamp_ = stamp;
    has_last_stamp_ = true;
    last_now_ = now;
    const std::string& frame = msg.header.frame_id;
    if (config_.height_from_first_sweep && !takeoff_in_odom_ &&
        config_.world_frame != config_.odom_frame) {
      // The take-off point: the first sweep's sensor in the odometry frame (the
      // latest pose there: this sweep's own may not be on tf yet).
      try {
        takeoff_in_odom_ = tf2::transformToEigen(
                               tf_buffer_->lookupTransform(config_.odom_frame, frame, ros::Time(0)))
                               .translation();
      } catch (const tf2::TransformException&) {
      }
    }
    if (!config_.deskew) sweep.time.clear();  // every point takes the pose at the stamp
    double duration = 0.0;
    for (double t : sweep.time) {
      if (std::isfinite(t)) duration = std::max(duration, t);
    }

    // world_T_sensor at the stamp, the end of the sweep and between.
    ros::Time end;
    end.fromSec(stamp + duration);
    if (!tf_buffer_->_frameExists(config_.world_frame)) {
      // Nothing on tf names the map frame yet (for hull: no marker sighting), so
      // waiting for it would only make the next sweeps drop as busy.
      skip(&waiting_for_world_, "waiting for " + config_.world_frame + ": no " +
                                    config_.world_frame +
                                    " on tf yet (marker_frame publishes it once the camera "
                                    "has seen the reference marker); sweep dropped");
      return;
    }
    std::string error;
    std::vector<common::StampedPose> samples;
    if (tf_buffer_->canTransform(config_.world_frame, frame, end, ros::Duration(config_.tf_timeout),
                                 &error)) {
      const int n = duration > 1e-6 ? config_.deskew_samples : 1;
      try {
        for (int k = 0; k < n; ++k) {
          ros::Time t;
          t.fromSec(n == 1 ? stamp : stamp + duration * k / (n - 1));
          samples.push_back(common::StampedPose::fromTransform(
              t.toSec(),
              tf2::transformToEigen(tf_buffer_->lookupTransform(config_.world_frame, frame, t))));
        }
      } catch (const tf2::TransformException& e) {
        error = e.what();
        samples.clear();
      }
    }
    // The pose of base_frame at the stamp, for the corrected odometry.
    std::optional<Eigen::Isometry3d> world_T_base;
    if (icp_ && !samples.empty()) {
      try {
        world_T_base = tf2::transformToEigen(
            tf_buffer_->lookupTransform(config_.world_frame, config_.base_frame, msg.header.stamp));
      } catch (const tf2::TransformException& e) {
        ROS_WARN_THROTTLE(config_.warning_period,
                          "tsdf_mapper: no transform %s <- %s at %.3f (%s): no corrected odometry",
                          config_.world_frame.c_str(), config_.base_frame.c_str(), stamp, e.what());
      }
    }
    if (samples.empty()) {
      skip(&dropped_no_tf_, "no transform " + config_.world_frame + " <- " + frame + " at " +
                                std::to_string(stamp) + " (" + error + "); sweep dropped");
      return;
    }
    // Interpolated between the samples; the slack covers the rounding of their stamps.
    const tsdf::SensorPoseFunction pose_at = tsdf::trajectoryPoseFunction(
        common::Trajectory(samples), Eigen::Isometry3d::Identity(), 1e-6);

    common::Stopwatch watch;
    tsdf::IntegrationStats stats;
    Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
    {
      std::lock_guard<std::mutex> lock(core_mutex_);
      if (!integrator_) {
        tsdf::IntegratorConfig c = config_.integrator;
        Eigen::Vector3d takeoff = samples.front().translation;
        if (config_.height_from_first_sweep) {
          if (takeoff_in_odom_) {
            try {
              takeoff = tf2::transformToEigen(tf_buffer_->lookupTransform(
                            config_.world_frame, config_.odom_frame, msg.header.stamp)) *
                        *takeoff_in_odom_;
            } catch (const tf2::TransformException&) {
            }
          }
          if (!has_height_reference_) {
            height_reference_ = static_cast<float>(takeoff.z());
            has_height_reference_ = true;
            ROS_INFO(
                "tsdf_mapper: integration starts %.2f m above the take-off point (the "
                "first sweep's sensor, z %.2f m in %s) or %.1f m away from it",
                c.height_threshold, height_reference_, config_.world_frame.c_str(),
                c.takeoff_radius);
          }
          c.height_threshold += height_reference_;
        }
        integrator_ = std::make_unique<tsdf::TsdfIntegrator>(layer_.get(), c);
        if (config_.height_from_first_sweep) integrator_->setTakeOffPoint(takeoff.cast<float>());
      }
      const tsdf::IcpIntegrationResult r =
          tsdf::integrateWithIcp(sweep, pose_at, icp_.get(), &correction_, integrator_.get());
      stats = r.stats;
      correction = correction_.correction();
      icp_accepted_ = correction_.accepted();
      icp_rejected_ = correction_.rejected();
      if (r.icp_run && !r.icp.accepted) {
        ROS_DEBUG("tsdf_mapper: ICP of the sweep at %.3f rejected: %s", stamp,
                  r.icp.reason.c_str());
      }
    }
    if (world_T_base) publishCorrected(msg.header.stamp, correction * *world_T_base);
    const double seconds = watch.seconds();
    if (stats.points > 0 && stats.skipped_below_height == stats.points) {
      ++below_height_;
      return;
    }
    ++integrated_;
    points_integrated_ += stats.integrated;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      times_.push_back(seconds);
    }
    ROS_DEBUG("tsdf_mapper: sweep at %.3f: %zu of %zu points integrated in %.1f ms", stamp,
              stats.integrated, stats.points, 1e3 * seconds);
  }

  void publishCorrected(const ros::Time& stamp, const Eigen::Isometry3d& world_T_base) {
    nav_msgs::Odometry odom;
    odom.header.stamp = stamp;
    odom.header.frame_id = config_.world_frame;
    odom.child_frame_id = config_.base_frame;
    odom.pose.pose = tf2::toMsg(world_T_base);
    odom_pub_.publish(odom);
    if (config_.publish_corrected_tf) {
      geometry_msgs::TransformStamped t = tf2::eigenToTransform(world_T_base);
      t.header.stamp = stamp;
      t.header.frame_id = config_.world_frame;
      t.child_frame_id = config_.corrected_frame;
      tf_broadcaster_.sendTransform(t);
    }
  }

  // --- ESDF

  // Brings the ESDF up to date (recomputes it when `full`) and publishes the slice.
  void publishEsdf(bool full) {
    const common::Stopwatch watch;
    sensor_msgs::PointCloud2 msg;
    {
      SnapshotLock snapshot = lockSnapshot();
      esdf_->updateFromTsdf(!full);
      snapshot.release();  // the slice reads the ESDF only
      common::PointCloud slice = esdf_layer_->slice(2, config_.esdf_slice_height);
      slice.frame_id = config_.world_frame;
      esdf_blocks_ = esdf_layer_->blockCount();
      conversions::toMsg(slice, &msg);
      msg.header.stamp = ros::Time::now();
      esdf_pub_.publish(msg);
    }
    std::lock_guard<std::mutex> lock(stats_mutex_);
    esdf_times_.push_back(watch.seconds());
  }

  bool generateEsdf(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    common::Stopwatch watch;
    publishEsdf(true);
    ROS_INFO("tsdf_mapper: ESDF generated: %zu blocks, %.2f s", esdf_blocks_.load(),
             watch.seconds());
    publishStatus(true);
    return true;
  }

  // --- mesh

  int blockId(const tsdf::Index3& block) {
    const auto it = block_ids_.find(block);
    if (it != block_ids_.end()) return it->second;
    const int id = static_cast<int>(block_ids_.size());
    block_ids_.emplace(block, id);
    return id;
  }

  visualization_msgs::Marker blockMarker(const tsdf::Index3& block, const ros::Time& stamp) {
    visualization_msgs::Marker m;
    m.header.frame_id = config_.world_frame;
    m.header.stamp = stamp;
    m.ns = "tsdf_mesh";
    m.id = blockId(block);
    const tsdf::BlockMesh* mesh = mesher_->blockMesh(block);
    if (mesh != nullptr) {
      conversions::toMarker(*mesh, colour_, &m);
    } else {
      m.action = visualization_msgs::Marker::DELETE;
    }
    return m;
  }

  static visualization_msgs::Marker deleteAll(const std::string& frame, const ros::Time& stamp) {
    visualization_msgs::Marker m;
    m.header.frame_id = frame;
    m.header.stamp = stamp;
    m.ns = "tsdf_mesh";
    m.action = visualization_msgs::Marker::DELETEALL;
    return m;
  }

  // The whole mesh for ~mesh (counted); the caller holds output_mutex_.
  shape_msgs::Mesh wholeMeshLocked() {
    ++whole_meshes_;
    return conversions::toShapeMsg(mesher_->combinedMesh());
  }

  // Every block, after a DELETEALL; the caller holds output_mutex_.
  visualization_msgs::MarkerArray allMarkersLocked(const ros::Time& stamp) {
    visualization_msgs::MarkerArray a;
    a.markers.push_back(deleteAll(config_.world_frame, stamp));
    for (const tsdf::Index3& b : mesher_->blockIndices())
      a.markers.push_back(blockMarker(b, stamp));
    return a;
  }

  // Re-meshes the changed blocks (every block when `full`) and publishes them.
  void publishMeshUpdate(bool full) {
    const common::Stopwatch watch;
    visualization_msgs::MarkerArray markers;
    shape_msgs::Mesh mesh;
    const bool send_mesh = full || mesh_pub_.getNumSubscribers() > 0;
    {
      // Published while output_mutex_ is held, so that the updates go out in order.
      SnapshotLock snapshot = lockSnapshot();
      const ros::Time stamp = ros::Time::now();
      mesher_->update(!full);
      snapshot.release();  // the messages read the mesh only
      if (full) {
        markers = allMarkersLocked(stamp);
      } else {
        for (const tsdf::Index3& b : mesher_->changedBlocks()) {
          // A block never published and now empty needs no DELETE.
          if (mesher_->blockMesh(b) == nullptr && block_ids_.count(b) == 0) continue;
          markers.markers.push_back(blockMarker(b, stamp));
        }
      }
      if (send_mesh && (full || !markers.markers.empty())) mesh = wholeMeshLocked();
      triangles_ = mesher_->triangleCount();
      if (!markers.markers.empty()) markers_pub_.publish(markers);
      if (send_mesh && (full || !markers.markers.empty())) mesh_pub_.publish(mesh);
    }
    std::lock_guard<std::mutex> lock(stats_mutex_);
    mesh_times_.push_back(watch.seconds());
  }

  // --- services

  bool generateMesh(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    common::Stopwatch watch;
    publishMeshUpdate(true);
    ROS_INFO("tsdf_mapper: mesh generated: %zu triangles in %zu blocks, %.2f s", triangles_.load(),
             blocks_.load(), watch.seconds());
    publishStatus(true);
    return true;
  }

  bool saveMesh(SaveFile::Request& req, SaveFile::Response& res) {
    return respond(req.path, res, "saving the mesh", [&] {
      publishMeshUpdate(false);  // up to date, and rviz sees what is saved
      common::TriangleMesh mesh;
      {
        std::lock_guard<std::mutex> lock(output_mutex_);
        mesh = mesher_->combinedMesh();
      }
      std::string refined;
      if (config_.refine_saved_mesh && !mesh.triangles.empty()) {
        mesh::RefineReport report;
        mesh = mesh::refineMesh(mesh, config_.refine, &report);
        refined = ", refined: " + std::to_string(report.components_removed) + " parts removed, " +
                  std::to_string(report.holes_filled) + " holes closed";
      }
      mesh.vertices.frame_id = config_.world_frame;
      common::writePly(req.path, mesh);
      return std::to_string(mesh.triangles.size()) + " triangles (" + config_.world_frame +
             refined + ") written to " + req.path;
    });
  }

  bool saveMap(SaveFile::Request& req, SaveFile::Response& res) {
    return respond(req.path, res, "saving the map", [&] {
      std::lock_guard<std::mutex> lock(core_mutex_);
      tsdf::saveLayer(req.path, *layer_);
      return std::to_string(layer_->blockCount()) + " blocks written to " + req.path;
    });
  }

  // Replaces the map with the one in the file; mapping goes on from there.
  bool loadMap(SaveFile::Request& req, SaveFile::Response& res) {
    return respond(req.path, res, "loading the map", [&] {
      tsdf::TsdfLayer loaded = tsdf::loadLayer(req.path);
      std::string note;
      {
        std::lock_guard<std::mutex> core(core_mutex_);
        std::lock_guard<std::mutex> output(output_mutex_);
        const bool geometry = loaded.voxelSize() != layer_->voxelSize() ||
                              loaded.voxelsPerSide() != layer_->voxelsPerSide();
        if (geometry) {
          note = " (its voxel size " + std::to_string(loaded.voxelSize()) + " m and " +
                 std::to_string(loaded.voxelsPerSide()) +
                 " voxels per side replace the parameters)";
          integrator_.reset();  // its truncation follows the voxel size
        }
        // Every loaded block is flagged: the next snapshot flags them all.
        resetMirrorLocked(loaded);
        *layer_ = std::move(loaded);
        mesher_->clear();
        if (esdf_ && geometry) makeEsdf();
        if (esdf_) esdf_->clear();
        // The odometry's relation to the loaded map is unknown: start from tf.
        correction_.reset();
        blocks_ = layer_->blockCount();
      }
      publishMeshUpdate(true);
      if (esdf_) publishEsdf(true);
      return std::to_string(blocks_.load()) + " blocks loaded from " + req.path + note;
    });
  }

  bool reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    {
      std::lock_guard<std::mutex> core(core_mutex_);
      std::lock_guard<std::mutex> output(output_mutex_);
      layer_->clear();
      mirror_->clear();
      mesher_->clear();
      block_ids_.clear();
      correction_.reset();
      if (esdf_) esdf_->clear();
      visualization_msgs::MarkerArray markers;
      markers.markers.push_back(deleteAll(config_.world_frame, ros::Time::now()));
      triangles_ = 0;
      blocks_ = 0;
      markers_pub_.publish(markers);
      mesh_pub_.publish(shape_msgs::Mesh());
    }
    if (esdf_) publishEsdf(false);  // an empty slice
    ROS_INFO("tsdf_mapper: map reset");
    publishStatus(true);
    return true;
  }

  // Answers a SaveFile request with `action` and publishes the status.
  bool respond(const std::string& path, SaveFile::Response& res, const char* what,
               const std::function<std::string()>& action) {
    nodes::answerSaveFile("tsdf_mapper", what, path, res, action);
    publishStatus(true);
    return true;
  }

  // --- status

  static diagnostic_msgs::KeyValue keyValue(const std::string& key, const std::string& value) {
    diagnostic_msgs::KeyValue kv;
    kv.key = key;
    kv.value = value;
    return kv;
  }

  size_t droppedBusy() const { return slot_.dropped(); }

  // Publishes the counters on /diagnostics, at most every status_period unless `now`.
  void publishStatus(bool now) {
    std::lock_guard<std::mutex> lock(status_mutex_);
    const ros::WallTime wall = ros::WallTime::now();
    if (!now && !last_status_.isZero() && (wall - last_status_).toSec() < config_.status_period) {
      return;
    }
    last_status_ = wall;
    diagnostic_msgs::DiagnosticStatus s;
    s.name = ros::this_node::getName() + ": mapping";
    const size_t no_tf = dropped_no_tf_;
    const size_t waiting = waiting_for_world_;
    s.level = no_tf > reported_no_tf_ || waiting > reported_waiting_
                  ? diagnostic_msgs::DiagnosticStatus::WARN
                  : diagnostic_msgs::DiagnosticStatus::OK;
    s.message = waiting > reported_waiting_ ? "waiting for " + config_.world_frame
                : no_tf > reported_no_tf_   ? "sweeps dropped without tf"
                                            : "ok";
    reported_no_tf_ = no_tf;
    reported_waiting_ = waiting;
    auto add = [&](const std::string& key, size_t value) {
      s.values.push_back(keyValue(key, std::to_string(value)));
    };
    add("received", received_);
    add("handled", handled_);
    add("integrated", integrated_);
    add("below_height", below_height_);
    add("dropped_busy", droppedBusy());
    add("dropped_no_tf", no_tf);
    add("dropped_waiting_for_world_frame", waiting);
    add("skipped_malformed", skipped_malformed_);
    add("failed", failed_);
    add("time_jumps", time_jumps_);
    add("points_integrated", points_integrated_);
    add("blocks", blocks_);
    add("triangles", triangles_);
    add("whole_meshes", whole_meshes_);
    add("esdf_blocks", esdf_blocks_);
    add("icp_accepted", icp_accepted_);
    add("icp_rejected", icp_rejected_);
    diagnostic_msgs::DiagnosticArray a;
    a.header.stamp = ros::Time::now();
    a.status.push_back(s);
    status_pub_.publish(a);
  }

  void logStats() {
    std::vector<double> times, mesh_times, esdf_times;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      times.swap(times_);
      mesh_times.swap(mesh_times_);
      esdf_times.swap(esdf_times_);
    }
    std::string icp;
    {
      std::lock_guard<std::mutex> lock(core_mutex_);
      blocks_ = layer_->blockCount();
      if (icp_) icp = "; ICP " + correction_.summary();
    }
    ROS_INFO(
        "tsdf_mapper: %zu sweeps integrated, %zu below the height threshold, %zu dropped "
        "(busy), %zu dropped (no tf), %zu malformed; %zu blocks (at most %zu held twice), %zu "
        "triangles; median "
        "%.1f ms per sweep over the last %zu, %.1f ms per mesh update (%zu), %.1f ms per ESDF "
        "update (%zu)%s",
        integrated_.load(), below_height_.load(), droppedBusy(), dropped_no_tf_.load(),
        skipped_malformed_.load(), blocks_.load(), peak_held_twice_.load(), triangles_.load(),
        1e3 * common::percentile(times, 0.5), times.size(),
        1e3 * common::percentile(mesh_times, 0.5), mesh_times.size(),
        1e3 * common::percentile(esdf_times, 0.5), esdf_times.size(), icp.c_str());
    publishStatus(true);
  }

  ros::NodeHandle nh_, pnh_;
  NodeConfig config_;
  std::unique_ptr<tf2_ros::Buffer> tf_buffer_;  // used by the worker only
  std::unique_ptr<tf2_ros::TransformListener> tf_listener_;
  ros::Subscriber sub_;
  tf2_ros::TransformBroadcaster tf_broadcaster_;
  ros::Publisher markers_pub_, mesh_pub_, odom_pub_, esdf_pub_, status_pub_;
  std::vector<ros::ServiceServer> services_;
  ros::WallTimer stats_timer_;
  std_msgs::ColorRGBA colour_;

  /// The sweep waiting for the worker; it counts the sweeps dropped (busy).
  common::WorkSlot<sensor_msgs::PointCloud2::ConstPtr> slot_{
      common::WorkSlot<sensor_msgs::PointCloud2::ConstPtr>::Policy::kReplaceWaiting};
  std::mutex stop_mutex_;            // guards stop_
  std::condition_variable stop_cv_;  // wakes the output thread (to stop)
  bool stop_ = false;
  std::thread worker_;
  std::thread output_thread_;

  /// Guards the map and what writes it: layer_, integrator_, icp_, correction_ and
  /// the height reference. Taken before output_mutex_.
  std::mutex core_mutex_;
  std::unique_ptr<tsdf::TsdfLayer> layer_;
  std::unique_ptr<tsdf::TsdfIntegrator> integrator_;  // made at the first sweep
  std::unique_ptr<tsdf::TsdfIcp> icp_;                // reads *layer_; null when disabled
  tsdf::IcpCorrection correction_;
  /// Guards the outputs: mirror_, mesher_, the ESDF and block_ids_; mesh and
  /// ESDF messages are published while it is held, so they go out in order.
  std::mutex output_mutex_;
  /// What the mesher and the ESDF read: a snapshot of layer_ during their
  /// updates (lockSnapshot), its blocks holding their flags.
  std::unique_ptr<tsdf::TsdfLayer> mirror_;
  std::unique_ptr<tsdf::Block> empty_block_;  ///< what mirror_'s blocks share between updates
  std::unique_ptr<tsdf::MeshIntegrator> mesher_;
  std::unique_ptr<tsdf::EsdfLayer> esdf_layer_;
  std::unique_ptr<tsdf::EsdfIntegrator> esdf_;  // null when disabled
  std::unordered_map<tsdf::Index3, int, tsdf::Index3Hash> block_ids_;
  float height_reference_ = 0.0f;
  bool has_height_reference_ = false;
  std::optional<Eigen::Vector3d> takeoff_in_odom_;  ///< the first sweep's sensor in odom_frame

  // Worker only.
  double last_stamp_ = 0.0;
  bool has_last_stamp_ = false;
  ros::Time last_now_;

  std::atomic<size_t> received_{0}, handled_{0}, integrated_{0}, below_height_{0};
  std::atomic<size_t> waiting_for_world_{0};  ///< sweeps dropped before world_frame existed
  std::atomic<size_t> dropped_no_tf_{0}, skipped_malformed_{0}, failed_{0}, time_jumps_{0};
  std::atomic<size_t> points_integrated_{0}, blocks_{0}, triangles_{0}, esdf_blocks_{0};
  std::atomic<size_t> whole_meshes_{0};     ///< shape_msgs/Mesh built for ~mesh
  std::atomic<size_t> peak_held_twice_{0};  ///< most blocks copied while a snapshot was held
  std::atomic<size_t> icp_accepted_{0}, icp_rejected_{0};
  std::mutex stats_mutex_;
  /// Integration (with ICP), mesh and ESDF update times since the last statistics line.
  std::vector<double> times_, mesh_times_, esdf_times_;
  std::mutex status_mutex_;
  ros::WallTime last_status_;
  size_t reported_no_tf_ = 0, reported_waiting_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "tsdf_mapper");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  NodeConfig config = readConfig(pnh);
  const std::string problem = checkConfig(&config);
  if (!problem.empty()) {
    ROS_FATAL("tsdf_mapper: bad parameters: %s", problem.c_str());
    return 1;
  }
  TsdfMapperNode node(nh, pnh, config);
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ros::waitForShutdown();
  return 0;
}
