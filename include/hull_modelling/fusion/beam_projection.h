#pragma once

// Where a sonar beam's return lies in the camera image, and the scale that a
// visual feature there gives. A return at range r on a beam is somewhere on the
// arc of the elevation fan, r (cos e d + sin e n) for e within half the vertical
// aperture (d the beam's zero-elevation direction, n the sonar's x, normal to
// its zero-elevation plane); the pinhole projection of that arc is a near
// vertical segment in the image (sonar and camera look the same way).

#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/frames/camera_model.h"

namespace hull_modelling {
namespace fusion {

/// A beam's return in the image (undistorted pixels): the projection of its
/// elevation arc, from `top` (e = +aperture/2, the sonar's x) to `bottom`.
struct BeamSegment {
  Eigen::Vector2d top = Eigen::Vector2d::Zero(), bottom = Eigen::Vector2d::Zero();
  /// Distance in pixels from `p` to the segment.
  double distance(const Eigen::Vector2d& p) const;
};

class BeamProjector {
 public:
  /// camera_T_sonar: the sonar in the camera's optical frame (z forward).
  /// Throws std::invalid_argument for a camera without positive focal lengths
  /// or an aperture outside (0, pi).
  BeamProjector(const frames::CameraModel& camera, const Eigen::Isometry3d& camera_T_sonar,
                double vertical_aperture);

  /// The segment of a return at `range` on the beam of direction `beam` (sonar
  /// frame, any length); nullopt when part of the arc lies behind the camera or
  /// outside the image, or the beam is along the sonar's x.
  std::optional<BeamSegment> project(const Eigen::Vector3d& beam, double range) const;

  /// The scale s at which the visual feature `feature` (camera optical frame, up
  /// to scale) lies `range` from the sonar: |s feature - sonar origin| = range,
  /// the root in front; nullopt when there is none (the sonar origin farther
  /// from the feature's ray than the range).
  std::optional<double> scaleOf(const Eigen::Vector3d& feature, double range) const;

  /// The undistorted pixel of a raw image point (the camera's distortion).
  Eigen::Vector2d undistort(const Eigen::Vector2d& raw) const;

 private:
  frames::CameraModel camera_;
  Eigen::Isometry3d camera_T_sonar_;
  double half_aperture_;
};

/// A visual feature: its position in the camera optical frame (up to scale) and
/// its raw pixel.
struct Feature {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

/// A beam's closest reliable return: its direction (sonar frame) and range, m.
struct AcousticReturn {
  Eigen::Vector3d beam = Eigen::Vector3d::UnitZ();
  double range = 0.0;
};

struct Match {
  size_t beam = 0;     ///< index into the returns
  size_t feature = 0;  ///< index into the features
  double ratio = 0.0;  ///< acoustic / visual distance from the sonar (the scale)
};

/// Matches each return to the closest feature (nearest the camera) whose pixel
/// lies within `max_pixels` of the return's segment, and gives each match's
/// ratio (BeamProjector::scaleOf). A feature serves one beam at most: the
/// beam whose segment it is nearest to.
std::vector<Match> matchReturns(const BeamProjector& projector,
                                const std::vector<AcousticReturn>& returns,
                                const std::vector<Feature>& features, double max_pixels = 3.0);

}  // namespace fusion
}  // namespace hull_modelling
