#pragma once

// Image footprints on the hull: which camera images are kept (one in every N,
// and every image a defect report names), where each kept image's centre ray
// meets the hull (exact ray-mesh intersection when a mesh is given, else the
// LiDAR points near the optical axis), and the outline its four corner rays
// draw on the hull. Driven by the image_footprints node and by offline_model.

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/frames/camera_model.h"

namespace hull_modelling {
namespace mesh {
class RayQuery;
}
namespace frames {

struct FootprintConfig {
  size_t select_every = 10;  ///< keep one image in every N (1: all)
  /// s: an image that was not kept is held this long for a defect report that
  /// arrives after it, and a report waits this long for an image that arrives
  /// after it.
  double report_window = 2.0;
  double stamp_tolerance = 1e-3;    ///< s: a report names the image stamped within it
  double max_range = 100.0;         ///< m: a centre ray meets the hull within it or not at all
  double lidar_axis_angle = 0.035;  ///< rad: LiDAR points this near the optical axis give the depth
  size_t lidar_min_points = 3;      ///< points near the axis a LiDAR depth needs
  /// m: LiDAR points this near the plane fitted to those round the axis are its
  /// inliers, plus lidar_inlier_distance_per_m for each metre of range (the
  /// LiDAR's noise and the hull's curvature across the cone both grow with it)
  double lidar_inlier_distance = 0.03;
  double lidar_inlier_distance_per_m = 0.003;  ///< m per m of range, added to the above

  /// The first problem of the configuration, or "".
  std::string check() const;
};

/// What placed a footprint's centre on the hull.
enum class HitSource { kNone, kMesh, kLidar };
const char* hitSourceName(HitSource s);
/// How a corner of the outline was found: its own ray met the mesh, or it met
/// the plane through the centre hit with the hull's normal there (a corner
/// ray that misses the mesh, or any corner from LiDAR), or neither (the ray
/// points away from that plane; the corner is NaN).
enum class CornerSource { kMesh, kPlane, kNone };
const char* cornerSourceName(CornerSource s);

/// Why an image got no footprint.
enum class FootprintFailure {
  kNone,
  kBadPose,        ///< non-finite or non-rigid camera pose
  kBadCamera,      ///< no image size or no positive focal length
  kNoDepthSource,  ///< neither a mesh nor a LiDAR sweep
  kMeshMissed,     ///< the centre ray does not meet the mesh within max_range
  kNoLidarPoints,  ///< fewer than lidar_min_points LiDAR points near the optical axis
};
const char* failureName(FootprintFailure f);

/// A defect seen in an image (the DefectReport message's content).
struct DefectReport {
  double stamp = 0.0;  ///< of the image
  float score = 0.0f;  ///< detector confidence in [0, 1]
  std::string label;
};

/// One kept image, placed on the hull. Positions are in the frame the pose is
/// given in (`hull`).
struct Footprint {
  double stamp = 0.0;
  uint64_t sequence = 0;   ///< index of the image among all images offered
  std::string image_file;  ///< name of the saved image (relative), "" when none
  Eigen::Vector3d camera_position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond camera_orientation = Eigen::Quaterniond::Identity();  ///< optical frame
  HitSource source = HitSource::kNone;
  Eigen::Vector3d hit = Eigen::Vector3d::Zero();     ///< where the centre ray meets the hull
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< hull normal there, facing the camera
  std::array<Eigen::Vector3d, 4>
      outline;  ///< corners: top left, top right, bottom right, bottom left
  std::array<CornerSource, 4> corner_source{};
  double distance = 0.0;    ///< m, camera to hit
  double incidence = 0.0;   ///< rad, between the centre ray and the normal
  double resolution = 0.0;  ///< mm per pixel at the hit (distance / (f cos incidence))
  size_t lidar_points = 0;  ///< LiDAR points near the axis (LiDAR footprints)
  /// LiDAR footprints: the centre is where the axis meets a plane fitted to
  /// those points (true), or at the median depth of those on the surface under
  /// the axis (or of all of them) when no plane fits (false).
  bool lidar_plane = false;
  bool defect = false;
  float score = 0.0f;               ///< the highest score of its reports
  std::string label;                ///< the label of that report
  bool selected_by_report = false;  ///< kept only because a report named it
};

/// A camera image as the footprints need it.
struct FootprintImage {
  double stamp = 0.0;
  Eigen::Isometry3d hull_T_camera = Eigen::Isometry3d::Identity();  ///< optical frame
  CameraModel camera;
  std::string image_file;
};

/// The footprint of one image: the centre ray against `mesh` when given, else
/// against `lidar_hull` (the sweep's points in the pose's frame, from the sweep
/// closest in time). `failure` says why there is none.
struct FootprintResult {
  Footprint footprint;
  FootprintFailure failure = FootprintFailure::kNone;
  bool ok() const { return failure == FootprintFailure::kNone; }
};
FootprintResult computeFootprint(const FootprintImage& image, const FootprintConfig& config,
                                 const mesh::RayQuery* mesh,
                                 const std::vector<Eigen::Vector3f>* lidar_hull);

/// The unit rays (optical frame) of the image centre and of its four outer
/// corners (top left, top right, bottom right, bottom left), through the
/// camera's distortion.
std::array<Eigen::Vector3d, 5> centreAndCornerRays(const CameraModel& camera);

/// Which images are kept: one in every N, plus every image a defect report
/// names. A report may come before or after its image: an image that is not
/// kept is held for report_window seconds (by stamp) and kept when a report
/// names it within that time; a report for an image not yet seen waits as
/// long. Stamps are expected in increasing order (a backward jump restarts).
class ImageSelector {
 public:
  enum class ImageDecision {
    kSelected,          ///< one in every N
    kSelectedByReport,  ///< a waiting report named it
    kHeld,              ///< not kept (yet): a report within the window keeps it
  };
  enum class ReportDecision {
    kMarkedSelected,  ///< the image was kept already: it is marked
    kSelectedHeld,    ///< a held image is kept now
    kWaiting,         ///< no such image yet: the report waits for it
    kTooLate,         ///< the image was dropped (older than the window)
    kInvalid,         ///< non-finite stamp or score
  };
  struct Counters {
    size_t images = 0;
    size_t selected = 0;            ///< one in every N
    size_t selected_by_report = 0;  ///< kept because a report named them
    size_t reports = 0;
    size_t reports_too_late = 0;   ///< the image was dropped already
    size_t reports_unmatched = 0;  ///< no image came within the window
    size_t reports_invalid = 0;
    size_t restarts = 0;  ///< backward jumps of the stamps
  };

  explicit ImageSelector(const FootprintConfig& config);

  ImageDecision addImage(double stamp);
  /// `stamp_of_image` receives the stamp of the image the report names (for
  /// kMarkedSelected and kSelectedHeld).
  ReportDecision addReport(const DefectReport& report, double* stamp_of_image = nullptr);
  /// Drops what is older than the window before `now` (also done by each call).
  void expire(double now);
  /// The reports that named an image (any decision but kInvalid), by image stamp.
  const std::vector<DefectReport>* reportsFor(double stamp) const;
  const Counters& counters() const { return counters_; }

 private:
  struct Waiting {
    DefectReport report;
    double received;  ///< newest image stamp when it came
  };
  FootprintConfig config_;
  Counters counters_;
  uint64_t index_ = 0;
  double newest_ = -std::numeric_limits<double>::infinity();
  std::deque<double> held_;       ///< stamps of recent images not kept
  std::vector<double> selected_;  ///< stamps of kept images (increasing)
  std::deque<Waiting> waiting_;   ///< reports whose image has not come yet
  std::vector<std::pair<double, std::vector<DefectReport>>> reports_;  ///< by image stamp
  void remember(const DefectReport& report, double stamp);
};

/// Selection and footprints together, for a node or a tool: offer every
/// image (with its pose and the depth source) and every defect report; the
/// kept images' footprints accumulate in order of their stamps. Footprints of
/// held images are computed when they are offered (they are cheap) and kept
/// only if a report names them in time.
class FootprintPipeline {
 public:
  struct Counters {
    size_t images = 0;
    size_t footprints = 0;        ///< kept images with a footprint
    size_t with_mesh = 0;         ///< centre from the mesh
    size_t with_lidar = 0;        ///< centre from LiDAR
    size_t corners_on_plane = 0;  ///< corners from the plane at the centre hit
    size_t skipped_bad_pose = 0;
    size_t skipped_bad_camera = 0;
    size_t skipped_no_depth = 0;  ///< no mesh and no sweep
    size_t skipped_mesh_missed = 0;
    size_t skipped_no_lidar_points = 0;
    size_t skipped_not_kept = 0;  ///< held, then dropped with no report
  };
  /// What became of an image or a report: a footprint that was kept now.
  struct Outcome {
    bool kept = false;  ///< a footprint was added (or marked, for a report)
    FootprintFailure failure = FootprintFailure::kNone;
    const Footprint* footprint = nullptr;  ///< the kept footprint, valid until the next call
  };

  /// Throws std::invalid_argument for a configuration that cannot work.
  explicit FootprintPipeline(const FootprintConfig& config);
  ~FootprintPipeline();

  /// The mesh the centre rays are cast against (nullptr: LiDAR only). The
  /// query must outlive its use.
  void setMesh(const mesh::RayQuery* mesh) { mesh_ = mesh; }

  /// An image with its pose and, without a mesh, the LiDAR points (in the
  /// pose's frame) of the sweep closest in time.
  Outcome addImage(const FootprintImage& image,
                   const std::vector<Eigen::Vector3f>* lidar_hull = nullptr);
  /// A defect report: marks its footprint (or keeps its held image).
  Outcome addReport(const DefectReport& report);

  const std::vector<Footprint>& footprints() const { return footprints_; }
  const Counters& counters() const { return counters_; }
  const ImageSelector& selector() const { return selector_; }
  const FootprintConfig& config() const { return config_; }

 private:
  struct Held {
    FootprintResult result;
  };
  Footprint* keep(const Footprint& f, bool by_report);
  void markDefects(Footprint* f);
  void dropExpired();
  void countFailure(FootprintFailure f);

  FootprintConfig config_;
  ImageSelector selector_;
  const mesh::RayQuery* mesh_ = nullptr;
  std::vector<Footprint> footprints_;
  std::deque<Held> held_;
  Counters counters_;
  uint64_t sequence_ = 0;
  double newest_ = -std::numeric_limits<double>::infinity();
};

/// Footprints as CSV (one row per footprint, a header row) and JSON (the
/// frame's name, the counters and one object per footprint), written
/// atomically. Throws IoError.
void writeFootprintsCsv(const std::string& path, const std::vector<Footprint>& footprints);
void writeFootprintsJson(const std::string& path, const std::vector<Footprint>& footprints,
                         const FootprintPipeline::Counters& counters,
                         const std::string& frame = "hull");
/// Reads what writeFootprintsCsv wrote. Throws IoError or FormatError.
std::vector<Footprint> readFootprintsCsv(const std::string& path);

}  // namespace frames
}  // namespace hull_modelling
