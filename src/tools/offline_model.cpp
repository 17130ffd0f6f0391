// offline_model: runs the LiDAR odometry over the sweeps of a bag, in message
// order and as fast as the CPU allows, and writes OUT/odometry.tum (one pose of
// base_link per sweep, stamped with the sweep's header stamp); then fuses the
// deskewed sweeps into a TSDF along that trajectory (or along given poses), each
// sweep first aligned to the TSDF by ICP, and writes the corrected poses to
// OUT/trajectory.tum, the mesh to OUT/mesh_raw.ply, its refinement (mesh_refine)
// to OUT/mesh.ply and the map to OUT/map.tsdf; then places the camera images on
// that mesh along that trajectory (OUT/footprints.json, OUT/footprints.csv,
// OUT/images/, OUT/coverage.ply, OUT/coverage.json: offline_footprints.cpp).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/buffer_core.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <CLI/CLI.hpp>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/frames/marker_frame.h"
#include "hull_modelling/mesh/refine.h"
#include "hull_modelling/odometry/lidar_odometry.h"
#include "hull_modelling/ros/image_conversions.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/icp.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/io.h"
#include "hull_modelling/tsdf/mesher.h"
#include "offline_auv.h"
#include "offline_footprints.h"
#include "offline_sonar.h"
#include "refine_options.h"

namespace hm = hull_modelling;

namespace {

struct Options {
  std::string bag;
  std::string out;
  std::string topic = "/ouster/points";
  std::string robot = "mav";
  std::string base_frame;  ///< empty: "<robot>/base_link"
  bool quiet = false;
  hm::odometry::OdometryConfig odometry;
  std::string poses;  ///< TUM file of base_link poses to use instead of the odometry
  bool tsdf = true;
  float voxel_size = 0.15f;
  int voxels_per_side = 16;
  hm::tsdf::IntegratorConfig integrator = hm::tsdf::IntegratorConfig::forLidar();
  hm::tsdf::MesherConfig mesher = hm::tsdf::MesherConfig::forLidar();
  hm::tsdf::TsdfIcpConfig icp;
  bool icp_given = false;  ///< --icp or --no-icp on the command line
  /// Whether the sweeps are aligned by ICP against the map: by default with the
  /// odometry, only on --icp with given poses.
  bool icpAgainstTheMap() const {
    return poses.empty() ? tsdf && icp.enabled : icp_given && icp.enabled;
  }
  /// The outputs in `hull` when the camera saw the reference marker.
  bool hull = true;
  std::string image_topic;        ///< empty: "/<robot>/camera/image_raw"
  std::string camera_info_topic;  ///< empty: "/<robot>/camera/camera_info"
  hm::frames::MarkerFrameConfig markers;
  bool refine = true;  ///< refine the mesh into OUT/mesh.ply
  hm::tools::RefineOptions refine_options;
  hm::mesh::RefineConfig refine_config;  ///< from refine_options, after parsing
  hm::tools::FootprintOfflineOptions footprints;
};

void addIcpOptions(CLI::App& app, Options& options) {
  hm::tsdf::TsdfIcpConfig& c = options.icp;
  const auto positive = CLI::PositiveNumber;
  const auto non_negative = CLI::NonNegativeNumber;
  app.add_flag("--icp,!--no-icp", c.enabled,
               "align each sweep to the TSDF before fusing it (default: on along the odometry, "
               "off along --poses)");
  app.add_option("--icp-min-map-sweeps", c.min_map_sweeps, "sweeps integrated before ICP starts")
      ->check(CLI::Range(0, 1000000));
  app.add_option("--icp-iterations", c.iterations, "Gauss-Newton iterations at most")
      ->check(CLI::Range(1, 1000));
  app.add_option("--icp-max-points", c.max_points, "points of a sweep used (subsampled)")
      ->check(CLI::Range(1, 10000000));
  app.add_option("--icp-min-range", c.min_range, "m; nearer points are not used")
      ->check(non_negative);
  app.add_option("--icp-max-range", c.max_range, "m; farther points are not used")->check(positive);
  app.add_option("--icp-min-weight", c.min_weight, "weight of a voxel used in the interpolation")
      ->check(non_negative);
  app.add_option("--icp-max-correspondence-distance", c.max_correspondence_distance,
                 "m from the surface; farther points are unmatched")
      ->check(positive);
  app.add_option("--icp-robust-scale", c.robust_scale, "m, Cauchy weight scale")->check(positive);
  app.add_option("--icp-min-points", c.min_points, "fewer matched points: rejected")
      ->check(CLI::Range(1, 10000000));
  app.add_option("--icp-min-inlier-fraction", c.min_inlier_fraction,
                 "fewer matched / used points: rejected")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--icp-min-observability", c.min_observability,
                 "eigenvalue of the normalised Hessian of an observed pose direction")
      ->check(positive);
  app.add_option("--icp-min-constrained-directions", c.min_constrained_directions,
                 "fewer observed pose directions: rejected")
      ->check(CLI::Range(0, 6));
  app.add_option("--icp-max-translation-step", c.max_translation_step,
                 "m; a larger correction of a sweep is rejected")
      ->check(positive);
  app.add_option("--icp-max-rotation-step", c.max_rotation_step,
                 "rad; a larger correction of a sweep is rejected")
      ->check(positive);
  app.add_option("--icp-convergence-translation", c.convergence_translation,
                 "m; a smaller step ends the iterations")
      ->check(non_negative);
  app.add_option("--icp-convergence-rotation", c.convergence_rotation,
                 "rad; a smaller step ends the iterations")
      ->check(non_negative);
  app.add_option("--icp-threads", c.threads, "threads of the ICP")->check(CLI::Range(1, 64));
}

void addOdometryOptions(CLI::App& app, hm::odometry::OdometryConfig& o) {
  hm::odometry::FeatureConfig& f = o.features;
  const auto positive = CLI::PositiveNumber;
  const auto non_negative = CLI::NonNegativeNumber;
  app.add_option("--r-min", f.r_min, "m; closer returns are dropped")->check(non_negative);
  app.add_option("--r-max", f.r_max, "m; farther returns are dropped")->check(positive);
  app.add_option("--robot-radius", f.robot_radius, "m; returns within it are the robot's")
      ->check(non_negative);
  app.add_option("--scan-lines", f.scan_lines, "scan lines of an unorganized cloud")
      ->check(CLI::Range(1, 1024));
  app.add_option("--vertical-fov", f.vertical_fov, "rad, of an unorganized cloud")->check(positive);
  app.add_option("--curvature-neighbours", f.neighbours, "points on each side for the curvature")
      ->check(CLI::Range(1, 50));
  app.add_option("--sectors", f.sectors, "sectors per scan line")->check(CLI::Range(1, 1000));
  app.add_option("--edges-per-sector", f.edges_per_sector, "edges kept per sector")
      ->check(CLI::Range(1, 1000));
  app.add_option("--curvature-threshold", f.curvature_threshold, "LOAM curvature of an edge")
      ->check(non_negative);
  app.add_flag("--planes,!--no-planes", f.planes, "also use planar (surface) points");
  app.add_option("--planes-per-sector", f.planes_per_sector, "planar points per sector")
      ->check(CLI::Range(0, 1000));
  app.add_option("--plane-threshold", f.plane_threshold, "curvature of a planar point (at most)")
      ->check(non_negative);
  app.add_option("--top-edges-per-sector", f.top_edges_per_sector,
                 "edges at the top of steep surfaces per sector of columns (height; 0: none)")
      ->check(CLI::Range(0, 10000));
  app.add_option("--occlusion-ratio", f.occlusion_ratio, "range jump of an occlusion boundary")
      ->check(non_negative);
  app.add_option("--parallel-ratio", f.parallel_ratio, "range step of a beam along a surface")
      ->check(non_negative);
  app.add_option("--max-gap", f.max_gap, "columns between neighbours along a line")
      ->check(CLI::Range(0, 100));

  app.add_option("--map-cell-size", o.map_cell_size, "m, cells of the global map")->check(positive);
  app.add_option("--map-voxel-size", o.map_voxel_size, "m, one edge point per voxel")
      ->check(positive);
  app.add_option("--local-map-radius", o.local_map_radius, "m around the robot")->check(positive);
  app.add_option("--local-map-update-distance", o.local_map_update_distance,
                 "m moved before the local map is rebuilt")
      ->check(non_negative);
  app.add_option("--local-map-update-angle", o.local_map_update_angle,
                 "rad turned before the local map is rebuilt")
      ->check(non_negative);
  app.add_option("--local-map-update-sweeps", o.local_map_update_sweeps,
                 "sweeps before the local map is rebuilt")
      ->check(CLI::Range(1, 100000));
  app.add_flag("--async-mapping,!--no-async-mapping", o.asynchronous_mapping,
               "map updates in their own thread (not reproducible; off by default)");
  app.add_option("--neighbours", o.neighbours, "k of the line and plane fits")
      ->check(CLI::Range(2, 100));
  app.add_option("--max-neighbour-distance", o.max_neighbour_distance,
                 "m; farther neighbours give no correspondence")
      ->check(positive);
  app.add_option("--linearity", o.linearity, "largest / second eigenvalue of a line fit")
      ->check(positive);
  app.add_option("--planarity", o.planarity, "smallest / second eigenvalue of a plane fit")
      ->check(positive);
  app.add_option("--max-fit-spread", o.max_fit_spread, "m across a fitted line or plane")
      ->check(positive);
  app.add_option("--min-fit-extent", o.min_fit_extent, "m along a fitted line or plane")
      ->check(non_negative);
  app.add_option("--association-passes", o.association_passes, "re-association passes")
      ->check(CLI::Range(1, 100));
  app.add_option("--solver-iterations", o.solver_iterations, "Ceres iterations per pass")
      ->check(CLI::Range(1, 1000));
  app.add_option("--correspondence-sigma", o.correspondence_sigma,
                 "m, expected point-to-line distance")
      ->check(positive);
  app.add_option("--robust-loss", o.robust_loss, "m, Cauchy loss scale")->check(positive);
  app.add_option("--near-range", o.near_range, "m; weight 1 / (1 + range / near_range)")
      ->check(positive);
  app.add_option("--prior-translation-sigma", o.prior_translation_sigma,
                 "m, constant-velocity prior per sweep")
      ->check(positive);
  app.add_option("--prior-rotation-sigma", o.prior_rotation_sigma,
                 "rad, constant-velocity prior per sweep")
      ->check(positive);
  app.add_option("--min-edges", o.min_edges, "fewer edges: follow the motion prior");
  app.add_option("--weak-direction-ratio", o.weak_direction_ratio,
                 "count a direction the scene fixes less than this fraction of the motion "
                 "prior as weak (0: off)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--consistency-sigma", o.consistency_sigma,
                 "m; down-weight map points whose residuals stay above this (0: off)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--consistency-rate", o.consistency_rate,
                 "rate of the running mean of each map point's squared residual")
      ->check(CLI::Range(1e-6, 1.0));
  app.add_flag("--deskew,!--no-deskew", o.deskew, "deskew sweeps with the motion estimate");
  app.add_flag("--refine-after-deskew,!--no-refine-after-deskew", o.refine_after_deskew,
               "register once more after deskewing with the motion found");
  app.add_option("--threads", o.threads, "Ceres threads")->check(CLI::Range(1, 64));
}

/// base_frame <- sensor_frame from the bag's /tf_static, or nullopt.
std::optional<Eigen::Isometry3d> staticExtrinsic(rosbag::Bag& bag, const std::string& base_frame,
                                                 const std::string& sensor_frame) {
  if (base_frame == sensor_frame) return Eigen::Isometry3d::Identity();
  tf2::BufferCore buffer;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/tf_static"))) {
    const auto tf = m.instantiate<tf2_msgs::TFMessage>();
    if (!tf) continue;
    for (const geometry_msgs::TransformStamped& t : tf->transforms) {
      buffer.setTransform(t, "bag");
    }
  }
  try {
    return tf2::transformToEigen(buffer.lookupTransform(base_frame, sensor_frame, ros::Time(0)));
  } catch (const tf2::TransformException&) {
    return std::nullopt;
  }
}

/// hull_T_odom from the bag's camera images of the marker bundle along the
/// odometry (the same frames pipeline as the marker_frame node, in message
/// order), or nullopt with the reason.
std::optional<Eigen::Isometry3d> alignToHull(rosbag::Bag& bag, const Options& options,
                                             const hm::common::Trajectory& odometry,
                                             std::string* why) {
  rosbag::View infos(bag, rosbag::TopicQuery(options.camera_info_topic));
  rosbag::View images(bag, rosbag::TopicQuery(options.image_topic));
  if (images.size() == 0) {
    *why = "no images on " + options.image_topic;
    return std::nullopt;
  }
  std::optional<hm::frames::CameraModel> camera;
  for (const rosbag::MessageInstance& m : infos) {
    const auto info = m.instantiate<sensor_msgs::CameraInfo>();
    if (!info) continue;
    try {
      camera = hm::conversions::fromMsg(*info);
      break;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "offline_model: warning: camera_info ignored: %s\n", e.what());
    }
  }
  if (!camera) {
    *why = "no usable camera_info on " + options.camera_info_topic;
    return std::nullopt;
  }
  hm::frames::MarkerFramePipeline pipeline(options.markers);
  hm::common::ProgressReporter progress("markers", images.size(), options.quiet);
  std::optional<Eigen::Isometry3d> base_T_camera;
  size_t unusable = 0, rejected = 0;
  for (const rosbag::MessageInstance& m : images) {
    progress.increment();
    const auto msg = m.instantiate<sensor_msgs::Image>();
    if (!msg) continue;
    if (!base_T_camera) {
      base_T_camera = staticExtrinsic(bag, options.base_frame, msg->header.frame_id);
      if (!base_T_camera) {
        *why = "no " + options.base_frame + " <- " + msg->header.frame_id + " in /tf_static";
        return std::nullopt;
      }
    }
    const std::optional<hm::common::StampedPose> pose = odometry.at(msg->header.stamp.toSec());
    if (!pose) continue;  // before the first or after the last sweep
    try {
      const hm::frames::GrayImage gray = hm::conversions::grayFromMsg(*msg);
      const Eigen::Isometry3d odom_T_camera = pose->transform() * *base_T_camera;
      const hm::frames::ImageResult r =
          pipeline.processImage(msg->header.stamp.toSec(), gray, *camera, &odom_T_camera);
      if (r.pose.markers > 0 && !r.pose.valid && ++rejected <= 3) {
        std::fprintf(stderr, "offline_model: marker pose at %.3f rejected: %s (%.1f m)\n",
                     msg->header.stamp.toSec(), r.pose.reason.c_str(), r.pose.distance);
      }
    } catch (const std::exception& e) {
      if (++unusable <= 3)
        std::fprintf(stderr, "offline_model: warning: image skipped: %s\n", e.what());
    }
  }
  progress.finish();
  const hm::frames::MarkerFramePipeline::Counters& c = pipeline.counters();
  std::printf(
      "markers: %zu images, %zu with the bundle, %zu poses (%zu rejected), %zu sightings "
      "accepted, %zu rejected\n",
      c.images, c.with_bundle, c.poses, c.rejected_poses, c.accepted, c.rejected_sightings);
  if (!pipeline.alignment().valid()) {
    *why = "no usable sighting of the reference marker on " + options.image_topic;
    return std::nullopt;
  }
  return pipeline.alignment().hullTOdom();
}

/// Fuses the bag's sweeps into a TSDF along `trajectory` (base_link poses),
/// each aligned to the TSDF first when `icp`, writes the mesh and the map, and
/// returns the (corrected) base_link pose of every fused sweep.
hm::common::Trajectory buildModel(rosbag::Bag& bag, const Options& options,
                                  const hm::common::Trajectory& trajectory,
                                  const Eigen::Isometry3d& base_T_sensor, bool icp) {
  if (trajectory.size() < 2) throw std::runtime_error("fewer than two poses: no model");
  hm::common::Stopwatch watch;
  hm::tsdf::TsdfLayer layer(options.voxel_size, options.voxels_per_side);
  hm::tsdf::IntegratorConfig config = options.integrator;
  // The height threshold counts from the first pose (the take-off point).
  config.height_threshold += static_cast<float>(
      (trajectory.poses().front().transform() * base_T_sensor).translation().z());
  hm::tsdf::TsdfIntegrator integrator(&layer, config);
  const hm::tsdf::TsdfIcp aligner(layer, options.icp);
  hm::tsdf::IcpCorrection correction;
  hm::common::Trajectory fused_poses;
  std::vector<double> icp_times;
  // Sweeps reach 0.1 s past the last pose's stamp: allow that much extrapolation.
  const hm::tsdf::SensorPoseFunction pose_at =
      hm::tsdf::trajectoryPoseFunction(trajectory, base_T_sensor, 0.2);
  rosbag::View sweeps(bag, rosbag::TopicQuery(options.topic));
  hm::common::ProgressReporter progress("fusing", sweeps.size(), options.quiet);
  size_t fused = 0, outside = 0;
  for (const rosbag::MessageInstance& m : sweeps) {
    progress.increment();
    const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (!msg) continue;
    hm::common::PointCloud sweep;
    try {
      sweep = hm::conversions::fromMsg(*msg);
    } catch (const std::exception&) {
      continue;  // reported by the odometry pass
    }
    try {
      const hm::tsdf::IcpIntegrationResult r = hm::tsdf::integrateWithIcp(
          sweep, pose_at, icp ? &aligner : nullptr, &correction, &integrator);
      ++fused;
      if (r.icp_run) icp_times.push_back(r.icp.seconds);
      const hm::common::StampedPose pose = hm::common::StampedPose::fromTransform(
          sweep.stamp, r.world_T_sensor * base_T_sensor.inverse());
      if (fused_poses.empty() || pose.stamp > fused_poses.endTime()) fused_poses.push_back(pose);
    } catch (const std::runtime_error&) {
      ++outside;  // no pose for this sweep (common::Error)
    }
  }
  progress.finish();
  hm::tsdf::saveLayer(options.out + "/map.tsdf", layer);
  hm::tsdf::MesherConfig mesher_config = options.mesher;
  mesher_config.colour_mode = hm::tsdf::MeshColourMode::kNone;  // LiDAR sweeps carry no colour
  hm::tsdf::MeshIntegrator mesher(&layer, mesher_config);
  mesher.update(false);
  const hm::common::TriangleMesh mesh = mesher.combinedMesh();
  hm::common::writePly(options.out + "/mesh_raw.ply", mesh);
  std::printf(
      "%zu sweeps fused (%zu without a pose) at %.2f m voxels: %zu blocks, %zu triangles "
      "in %s/mesh_raw.ply, map in %s/map.tsdf; %.1f s\n",
      fused, outside, options.voxel_size, layer.blockCount(), mesh.triangles.size(),
      options.out.c_str(), options.out.c_str(), watch.seconds());
  if (icp) {
    std::printf("ICP: %s; %.1f ms median, %.1f ms 95th percentile per sweep\n",
                correction.summary().c_str(), 1e3 * hm::common::percentile(icp_times, 0.5),
                1e3 * hm::common::percentile(icp_times, 0.95));
  } else {
    std::printf("ICP off\n");
  }
  if (options.refine && !mesh.triangles.empty()) {
    hm::mesh::RefineReport report;
    const hm::common::TriangleMesh refined =
        hm::mesh::refineMesh(mesh, options.refine_config, &report, nullptr, !options.quiet);
    hm::common::writePly(options.out + "/mesh.ply", refined);
    std::printf("refined mesh in %s/mesh.ply:\n%s", options.out.c_str(),
                hm::mesh::formatRefineReport(report).c_str());
  } else if (options.refine) {
    std::printf("no triangles: nothing to refine\n");
  }
  return fused_poses;
}

/// The camera images on the model just written (OUT/mesh.ply, else
/// OUT/mesh_raw.ply), along `trajectory` (base_link poses in `frame`).
void placeImages(rosbag::Bag& bag, const Options& options, const hm::common::Trajectory& trajectory,
                 const std::string& frame) {
  if (!options.footprints.enabled) return;
  const std::string refined = options.out + "/mesh.ply", raw = options.out + "/mesh_raw.ply";
  const std::string path =
      options.refine && std::filesystem::is_regular_file(refined) ? refined : raw;
  if (!std::filesystem::is_regular_file(path)) {
    std::printf("footprints: no mesh: skipped\n");
    return;
  }
  const hm::common::TriangleMesh mesh = hm::common::readPly(path);
  hm::tools::FootprintInputs in;
  in.out = options.out;
  in.frame = frame;
  in.image_topic = options.image_topic;
  in.camera_info_topic = options.camera_info_topic;
  in.trajectory = &trajectory;
  in.mesh = &mesh;
  in.extrinsic = [&](const std::string& camera_frame) {
    return staticExtrinsic(bag, options.base_frame, camera_frame);
  };
  in.quiet = options.quiet;
  hm::tools::runFootprints(bag, options.footprints, in);
}

int run(Options& options) {
  if (!std::filesystem::is_regular_file(options.bag)) {
    throw std::runtime_error("no bag file " + options.bag);
  }
  if (options.base_frame.empty()) options.base_frame = options.robot + "/base_link";
  if (options.image_topic.empty()) options.image_topic = "/" + options.robot + "/camera/image_raw";
  if (options.camera_info_topic.empty()) {
    options.camera_info_topic = "/" + options.robot + "/camera/camera_info";
  }
  if (options.footprints.defect_topic.empty()) {
    options.footprints.defect_topic = "/" + options.robot + "/defect_reports";
  }
  std::filesystem::create_directories(options.out);
  rosbag::Bag bag(options.bag, rosbag::bagmode::Read);
  rosbag::View sweeps(bag, rosbag::TopicQuery(options.topic));
  if (sweeps.size() == 0) throw std::runtime_error("no message on " + options.topic);

  if (!options.poses.empty()) {
    // Given poses: no odometry; the extrinsic comes from the first sweep's frame.
    const hm::common::Trajectory given = hm::common::readTum(options.poses);
    const auto first = sweeps.begin()->instantiate<sensor_msgs::PointCloud2>();
    if (!first) throw std::runtime_error(options.topic + " does not hold PointCloud2 messages");
    const auto extrinsic = staticExtrinsic(bag, options.base_frame, first->header.frame_id);
    if (!extrinsic) {
      std::fprintf(stderr,
                   "offline_model: warning: no %s <- %s in /tf_static; using the identity\n",
                   options.base_frame.c_str(), first->header.frame_id.c_str());
    }
    const bool icp = options.icpAgainstTheMap();
    const hm::common::Trajectory fused =
        buildModel(bag, options, given, extrinsic.value_or(Eigen::Isometry3d::Identity()), icp);
    const std::string tum = options.out + "/trajectory.tum";
    hm::common::writeTum(tum, fused);
    std::printf("%zu poses of %s%s in %s\n", fused.size(), options.base_frame.c_str(),
                icp ? " (corrected by ICP)" : "", tum.c_str());
    placeImages(bag, options, fused, "poses");
    return 0;
  }
  hm::common::Stopwatch watch;
  std::unique_ptr<hm::odometry::LidarOdometry> odometry;
  std::string sensor_frame;
  std::vector<double> times;
  size_t count = 0, tracked = 0, weak = 0, featureless = 0, skipped = 0, resets = 0, warnings = 0;
  auto warn = [&](const std::string& text) {
    // The first few, then a count in the summary.
    if (++warnings <= 5) std::fprintf(stderr, "offline_model: warning: %s\n", text.c_str());
  };
  hm::common::ProgressReporter progress("odometry", sweeps.size(), options.quiet);
  for (const rosbag::MessageInstance& m : sweeps) {
    progress.increment();
    ++count;
    const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (!msg) {
      ++skipped;
      warn("message on " + options.topic + " is a " + m.getDataType() + ", not a PointCloud2");
      continue;
    }
    hm::common::PointCloud sweep;
    try {
      sweep = hm::conversions::fromMsg(*msg);
    } catch (const std::exception& e) {
      ++skipped;
      warn(std::string("malformed sweep skipped: ") + e.what());
      continue;
    }
    if (!odometry) {
      sensor_frame = msg->header.frame_id;
      const auto extrinsic = staticExtrinsic(bag, options.base_frame, sensor_frame);
      options.odometry.base_T_sensor = extrinsic.value_or(Eigen::Isometry3d::Identity());
      if (!extrinsic) {
        std::fprintf(stderr,
                     "offline_model: warning: no %s <- %s in /tf_static; using the identity\n",
                     options.base_frame.c_str(), sensor_frame.c_str());
      }
      odometry = std::make_unique<hm::odometry::LidarOdometry>(options.odometry);
    } else if (msg->header.frame_id != sensor_frame) {
      ++skipped;
      warn("sweep in frame '" + msg->header.frame_id + "' skipped; the odometry runs on '" +
           sensor_frame + "'");
      continue;
    }
    const hm::odometry::OdometryResult r = odometry->process(sweep);
    times.push_back(r.seconds);
    using S = hm::odometry::OdometryResult::Status;
    weak += r.weak.count > 0;
    switch (r.status) {
      case S::kTracking:
      case S::kFirst:
        ++tracked;
        break;
      case S::kFeatureless:
        ++featureless;
        break;
      case S::kSkipped:
        ++skipped;
        warn("sweep at " + std::to_string(r.stamp) + " skipped: " + r.message);
        break;
      case S::kReset:
        ++tracked;
        ++resets;
        warn("time went backwards at " + std::to_string(r.stamp) + ": odometry reset");
        break;
    }
  }
  progress.finish();
  if (!odometry) throw std::runtime_error("no usable sweep on " + options.topic);
  odometry->waitForMapping();
  // The odometry alone, and as the final estimate until ICP corrects it.
  const std::string tum = options.out + "/trajectory.tum";
  hm::common::writeTum(options.out + "/odometry.tum", odometry->trajectory());
  hm::common::writeTum(tum, odometry->trajectory());
  // The shared frame: hull <- odom from the camera's sightings of the marker.
  hm::common::Trajectory trajectory = odometry->trajectory();
  std::string frame = options.robot + "/odom", why = "--no-hull";
  if (options.hull) {
    if (const auto hull_T_odom = alignToHull(bag, options, trajectory, &why)) {
      hm::common::Trajectory in_hull;
      for (const hm::common::StampedPose& p : trajectory.poses()) {
        in_hull.push_back(
            hm::common::StampedPose::fromTransform(p.stamp, *hull_T_odom * p.transform()));
      }
      trajectory = in_hull;
      frame = "hull";
    }
  }
  std::printf("outputs in %s%s\n", frame.c_str(),
              frame == "hull" ? "" : (" (" + why + ")").c_str());
  hm::common::writeTum(tum, trajectory);
  const bool icp = options.icpAgainstTheMap();
  size_t final_poses = trajectory.size();
  if (options.tsdf) {
    const hm::common::Trajectory fused =
        buildModel(bag, options, trajectory, options.odometry.base_T_sensor, icp);
    if (icp) {
      hm::common::writeTum(tum, fused);
      final_poses = fused.size();
    }
    placeImages(bag, options, icp ? fused : trajectory, frame);
  }

  const double median = hm::common::percentile(times, 0.5),
               p95 = hm::common::percentile(times, 0.95);
  std::printf(
      "%zu sweeps: %zu tracked (%zu with weak directions), %zu featureless, %zu skipped%s; "
      "%.1f ms median, %.1f ms 95th percentile per sweep; %.1f s in all\n",
      count, tracked, weak, featureless, skipped,
      resets ? (", " + std::to_string(resets) + " resets").c_str() : "", 1e3 * median, 1e3 * p95,
      watch.seconds());
  if (warnings > 5) std::printf("%zu warnings (the first 5 shown)\n", warnings);
  std::printf("%zu poses of %s%s in %s, the odometry alone in %s/odometry.tum\n", final_poses,
              options.base_frame.c_str(), icp ? " (corrected by ICP)" : "", tum.c_str(),
              options.out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Runs the LiDAR odometry over a bag's sweeps (OUT/odometry.tum), fuses them into a TSDF, "
      "each aligned to it by ICP first, and writes the corrected poses OUT/trajectory.tum, "
      "OUT/mesh_raw.ply, the refined OUT/mesh.ply and the map OUT/map.tsdf."};
  app.option_defaults()->always_capture_default();
  Options options;
  options.odometry.asynchronous_mapping = false;  // reproducible by default
  app.add_option("--bag", options.bag, "input bag")->required();
  app.add_option("--out", options.out, "output folder")->required();
  app.add_option("--topic", options.topic, "sweep topic (sensor_msgs/PointCloud2)");
  app.add_option("--robot", options.robot, "frame prefix: <robot>/base_link");
  app.add_option("--base-frame", options.base_frame, "pose frame (default <robot>/base_link)");
  app.add_flag("--quiet", options.quiet, "no progress output");
  std::string pipeline = "lidar";
  app.add_option("--pipeline", pipeline,
                 "lidar: the model from the MAV's LiDAR (the options above and below); sonar: "
                 "the inspection map from an AUV's sonar (OUT/inspection_map.bt, "
                 "OUT/sonar_cloud.ply, OUT/sonar_summary.json; the sonar options); auv: the "
                 "camera's visual odometry and the sonar's scale for it (OUT/vo_trajectory.tum, "
                 "OUT/metric_trajectory.tum, OUT/scale.csv, OUT/auv_summary.json; the auv "
                 "options, --image-topic, --camera-info-topic) beside the sonar's files")
      ->check(CLI::IsMember({"lidar", "sonar", "auv"}));
  hm::tools::SonarOfflineOptions sonar;
  hm::tools::addSonarOptions(app, &sonar);
  hm::tools::AuvOfflineOptions auv;
  hm::tools::addAuvOptions(app, &auv);
  app.add_option("--poses", options.poses,
                 "TUM file of base_link poses (ground truth or another system's) to fuse the "
                 "sweeps along, instead of the odometry");
  app.add_flag("--tsdf,!--no-tsdf", options.tsdf, "fuse the sweeps and mesh them");
  app.add_flag("--hull,!--no-hull", options.hull,
               "express trajectory.tum, the mesh and the map in hull when the camera saw the "
               "reference marker (else in <robot>/odom, and said so)");
  app.add_option("--image-topic", options.image_topic,
                 "camera images (default /<robot>/camera/image_raw)");
  app.add_option("--camera-info-topic", options.camera_info_topic,
                 "the camera's calibration (default /<robot>/camera/camera_info)");
  hm::frames::MarkerSpec& reference = options.markers.bundle.markers.front();
  app.add_option("--marker-family", reference.family, "the reference marker's family");
  app.add_option("--marker-id", reference.id, "the reference marker's id")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--marker-size", reference.size, "m, the reference marker's black square")
      ->check(CLI::PositiveNumber);
  app.add_option("--voxel-size", options.voxel_size, "m, TSDF voxel size")
      ->check(CLI::Range(0.01, 5.0));
  app.add_option("--voxels-per-side", options.voxels_per_side, "voxels along a block side")
      ->check(CLI::Range(2, 64));
  hm::tsdf::IntegratorConfig& t = options.integrator;
  app.add_option("--truncation-voxels", t.truncation_voxels, "truncation distance in voxels")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-range", t.max_range, "m; farther points are not fused")
      ->check(CLI::PositiveNumber);
  app.add_option("--tsdf-robot-radius", t.robot_radius, "m; nearer points are not fused")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--height-threshold", t.height_threshold,
                 "m above the first pose before anything is fused");
  app.add_option("--takeoff-radius", t.takeoff_radius,
                 "m (horizontally) from the first pose after which fusing starts at any height "
                 "(a bag recorded in flight; 0: off)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--behind-truncation-voxels", t.behind_truncation_voxels,
                 "voxels; with normal distances the band ends this far behind the surface "
                 "(0: at the truncation)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--normal-distance,!--no-normal-distance", t.normal_distance,
               "distances along the surface normals from the sweep's grid, else along the rays");
  app.add_option("--normal-max-range-jump", t.normal_max_range_jump,
                 "fraction of the range; farther grid neighbours are across a depth edge")
      ->check(CLI::PositiveNumber);
  app.add_option("--normal-min-cos-incidence", t.normal_min_cos_incidence,
                 "flatter normals fall back to the distance along the ray")
      ->check(CLI::Range(0.0, 0.999));
  app.add_option("--normal-max-off-plane-voxels", t.normal_max_off_plane_voxels,
                 "voxels; a grid neighbour farther from the tangent plane (an edge, a thin part) "
                 "leaves the normal out")
      ->check(CLI::PositiveNumber);
  app.add_flag("--normal-footprint,!--no-normal-footprint", t.normal_footprint,
               "with normal distances, each return also fills its share of the surface, "
               "halfway to its grid neighbours, so far returns leave no gaps (default: on)");
  app.add_option("--footprint-max-voxels", t.footprint_max_voxels,
                 "voxels; the widest neighbour spacing a footprint fills")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--mesh-max-crossing-jump-voxels", options.mesher.max_crossing_jump_voxels,
                 "voxels; crossings between more distant values are not meshed (views that "
                 "disagree; 0: off)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--carve-free-space", t.carve_free_space, "update the whole ray, not only the band");
  app.add_option("--tsdf-threads", t.threads, "threads of the integrator")
      ->check(CLI::Range(1, 64));
  addOdometryOptions(app, options.odometry);
  addIcpOptions(app, options);
  app.add_flag("--refine,!--no-refine", options.refine,
               "refine the mesh into OUT/mesh.ply (the options below are those of refine_mesh)");
  options.refine_options.color_mode = "height";
  hm::tools::addRefineOptions(app, &options.refine_options);
  hm::tools::addFootprintOptions(app, &options.footprints);
  try {
    app.parse(argc, argv);
    options.icp_given = app.get_option("--icp")->count() > 0;
    options.refine_config = options.refine_options.finish();
    std::string problem = options.footprints.footprints.check();
    if (problem.empty()) problem = options.footprints.coverage.check();
    if (!problem.empty()) throw std::invalid_argument("footprints: " + problem);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "offline_model: %s (see --help)\n", e.what());
    return e.get_exit_code() ? e.get_exit_code() : 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "offline_model: %s (see --help)\n", e.what());
    return 2;
  }
  if (!(options.odometry.features.r_max > options.odometry.features.r_min)) {
    std::fprintf(stderr, "offline_model: --r-max must exceed --r-min\n");
    return 2;
  }
  try {
    if (pipeline == "sonar" || pipeline == "auv") {
      sonar.bag = options.bag;
      sonar.out = options.out;
      sonar.poses = options.poses;
      sonar.quiet = options.quiet;
      // The poses' frame: given, or <robot>/base_link for a given robot, else
      // from the sonar's frame (runSonar).
      sonar.base_frame = options.base_frame;
      if (sonar.base_frame.empty() && app.get_option("--robot")->count() > 0) {
        sonar.base_frame = options.robot + "/base_link";
      }
      if (pipeline == "sonar") return hm::tools::runSonar(sonar);
      // auv: the camera topics of <robot> (auv unless given).
      const std::string robot = app.get_option("--robot")->count() > 0 ? options.robot : "auv";
      auv.image_topic =
          options.image_topic.empty() ? "/" + robot + "/camera/image_raw" : options.image_topic;
      auv.camera_info_topic = options.camera_info_topic.empty()
                                  ? "/" + robot + "/camera/camera_info"
                                  : options.camera_info_topic;
      auv.sonar = sonar;
      return hm::tools::runAuv(auv);
    }
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "offline_model: %s\n", e.what());
    return 1;
  }
}
