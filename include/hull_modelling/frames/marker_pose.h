#pragma once

// The pose of the camera in `hull` from the markers in view, each with a known
// pose in `hull` (one rigid bundle).

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/frames/camera_model.h"
#include "hull_modelling/frames/marker_detector.h"

namespace hull_modelling {
namespace frames {

/// A marker with a known pose in `hull`.
struct MarkerSpec {
  std::string family = "tag36h11";
  int id = 0;
  double size = 0.4;  ///< side of the black square, m (libapriltag's tag size)
  /// Pose of the tag frame (x right, y down as seen from the front, z into the
  /// surface) in `hull`.
  Eigen::Isometry3d hull_T_tag = Eigen::Isometry3d::Identity();
};

/// hull_T_tag of the reference marker: `hull` has its origin at the tag's
/// centre, x along the tag's rows to the right (as seen from the front), y into
/// the surface (away from the viewer), z towards the tag's top edge. For a tag
/// mounted upright on a vertical surface, z is up, as REP-103 wants.
Eigen::Isometry3d referenceTagPose();

/// hull_T_tag of a marker from a position (m) and roll, pitch, yaw (rad, fixed
/// axes x, y, z) of its pose relative to the upright reference convention: all
/// zero is the reference marker itself.
Eigen::Isometry3d tagPoseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);

/// The markers fixed to the structure. The first is the reference marker.
struct MarkerBundle {
  std::vector<MarkerSpec> markers;

  /// The spec of a detection, or nullptr when it is not part of the bundle.
  const MarkerSpec* find(const std::string& family, int id) const;
  /// The first problem (no marker, a size that is not positive, a repeated
  /// family and id), or an empty string.
  std::string check() const;
  /// The families of the markers, each once.
  std::vector<std::string> families() const;
};

struct PoseConfig {
  /// Sightings whose RMS reprojection error is above it are rejected, px.
  double max_reprojection_error = 1.5;
  /// Planar ambiguity: the best solution's RMS error over that of the best
  /// solution that differs from it by more than ambiguity_angle; above this
  /// ratio the sighting is rejected as ambiguous.
  double max_ambiguity = 0.5;
  double ambiguity_angle = 0.0087;  ///< rad (0.5 deg): closer solutions are one
  double corner_sigma = 0.1;        ///< px, the floor of the corner noise in the weight
  /// Ill-conditioned views (a small marker seen frontally, whose tilt the
  /// corners hardly fix) are rejected when the standard deviation of the
  /// camera's position in `hull` along its worst direction exceeds this, m
  /// (from the corners' information with the noise above).
  double max_position_sigma = 0.03;
  double min_side = 12.0;  ///< px: smaller markers in the image are not used
  int iterations = 15;     ///< Gauss-Newton iterations of the refinement

  std::string check() const;
};

/// The camera's pose from one image.
struct BundlePose {
  bool valid = false;
  std::string reason;  ///< why the sighting was rejected (when not valid)
  Eigen::Isometry3d camera_T_hull = Eigen::Isometry3d::Identity();
  double reprojection_error = 0.0;  ///< RMS over the corners used, px
  double ambiguity = 0.0;           ///< best / second error ratio (0: no second solution)
  double distance = 0.0;            ///< camera to the nearest marker used, m
  double incidence = 0.0;       ///< angle between that marker's normal and the line of sight, rad
  double position_sigma = 0.0;  ///< m, of the camera in `hull` along the worst direction
  int markers = 0;              ///< markers used
  std::vector<size_t> used;     ///< indices of the detections used
  /// Information (inverse covariance) of camera_T_hull for the perturbation
  /// (dt, dphi): t' = t + dt, R' = exp(dphi) R, both in the camera frame.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

/// Estimates camera_T_hull from the detections of the bundle's markers: both
/// solutions of the planar ambiguity of each marker (IPPE) seed a Gauss-Newton
/// refinement over every corner in view; the best is kept unless the second is
/// too close in error to tell apart, or its error is too large.
BundlePose estimateBundlePose(const std::vector<MarkerDetection>& detections,
                              const CameraModel& camera, const MarkerBundle& bundle,
                              const PoseConfig& config);

}  // namespace frames
}  // namespace hull_modelling
