#pragma once

// The sonar's scale for monocular visual odometry, as one pipeline: the
// odometry's frames (poses and tracked points, up to scale) and the sonar's
// pings come in time order; at each ping, each beam's closest reliable return
// (the sonar module's detector) is matched to the visual feature nearest the
// camera within its image segment, with the camera placed at the ping's stamp
// (between the frames around it, or ahead of the last along its motion), and
// the ratios update the scale estimate. The metric pose is the odometry's with
// its translation scaled by the estimate.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/frames/camera_model.h"
#include "hull_modelling/fusion/beam_projection.h"
#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/fusion/scale_estimator.h"
#include "hull_modelling/sonar/detector.h"
#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace fusion {

struct SonarCameraScaleConfig {
  /// The scale wants the surest returns: a weak leading edge comes from the
  /// top or bottom of the fan, not from where the feature is (bench_fusion,
  /// seed 1: scale error 2.0 % and a jump followed in 3.6 s at the mapper's
  /// gate of 80, 1.75 % and 1.0 s at 100, 1.49 % and 0.5 s at 130).
  SonarCameraScaleConfig() { detector.min_intensity = 130.0f; }
  ScaleEstimatorConfig estimator;
  sonar::DetectorConfig detector;
  double vertical_aperture = 20.0 * M_PI / 180.0;  ///< rad, of the sonar's fan
  double max_pixels = 3.0;                         ///< from a beam's segment to its feature
  /// s: a ping this far past the last frame (or before the first) is not used.
  double max_extrapolation = 0.3;
  /// Throws std::invalid_argument naming the first bad value.
  void validate() const;
};

/// What one ping did.
struct ScaleUpdate {
  bool used = false;       ///< the ping met a visual frame to match against
  size_t returns = 0;      ///< beams with a return
  size_t matches = 0;      ///< returns matched to a feature
  ScaleEstimate estimate;  ///< after the ping
};

class SonarCameraScale {
 public:
  /// camera_T_sonar: the sonar in the camera's optical frame. Throws
  /// std::invalid_argument for a bad config or camera.
  SonarCameraScale(const frames::CameraModel& camera, const Eigen::Isometry3d& camera_T_sonar,
                   const SonarCameraScaleConfig& config = SonarCameraScaleConfig());

  /// A frame of the visual odometry; frames without a pose are ignored, a new
  /// map restarts the estimate (a new map id).
  void addFrame(double stamp, const MonoFrame& frame);
  /// A sonar ping (its stamp in ping.stamp). Throws common::FormatError for a
  /// malformed ping (validatePing). `mutate`, when given, may alter the returns
  /// before they are matched (the benches inject outliers so).
  ScaleUpdate addPing(const sonar::Ping& ping,
                      const std::function<void(std::vector<AcousticReturn>*)>& mutate = nullptr);

  const ScaleEstimate& estimate() const { return estimator_.estimate(); }
  /// The last frame's pose with the translation scaled by the estimate (in the
  /// map's frame, metres); nullopt without a frame or an estimate.
  std::optional<Eigen::Isometry3d> metricPose() const;
  uint32_t mapId() const { return map_id_; }
  void reset();

 private:
  /// The camera at `stamp` from the frames kept.
  std::optional<Eigen::Isometry3d> cameraAt(double stamp) const;

  SonarCameraScaleConfig config_;
  frames::CameraModel camera_;
  BeamProjector projector_;
  sonar::PingDetector detector_;
  ScaleEstimator estimator_;
  std::deque<common::StampedPose> frames_;  ///< world_T_camera of the last few frames
  std::vector<Eigen::Vector3d> points_;     ///< the last frame's features, in the map frame
  uint32_t map_id_ = 0;
};

}  // namespace fusion
}  // namespace hull_modelling
