#pragma once

// The marker_frame pipeline: detect the bundle's markers in an image, estimate
// the camera's pose in `hull`, and fold the sighting into the alignment
// hull_T_odom. Driven by the marker_frame node and by offline_model.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/frames/alignment.h"
#include "hull_modelling/frames/camera_model.h"
#include "hull_modelling/frames/marker_detector.h"
#include "hull_modelling/frames/marker_pose.h"

namespace hull_modelling {
namespace frames {

struct MarkerFrameConfig {
  MarkerBundle bundle{{MarkerSpec{"tag36h11", 0, 0.4, referenceTagPose()}}};
  DetectorConfig detector;  ///< its families are set from the bundle
  PoseConfig pose;
  AlignmentConfig alignment;

  std::string check() const;
};

struct ImageResult {
  std::vector<MarkerDetection> detections;  ///< every marker found, of the bundle or not
  BundlePose pose;                          ///< valid when the bundle's pose was found
  bool sighting = false;                    ///< the pose was handed to the alignment
  AlignmentFilter::Verdict verdict = AlignmentFilter::Verdict::kInvalid;
  double seconds = 0.0;  ///< detection and pose
};

class MarkerFramePipeline {
 public:
  struct Counters {
    size_t images = 0;
    size_t with_bundle = 0;  ///< images with a marker of the bundle
    size_t poses = 0;        ///< valid poses
    size_t rejected_poses = 0;
    size_t accepted = 0;  ///< sightings folded into the alignment
    size_t rejected_sightings = 0;
    size_t restarts = 0;
  };

  /// Throws std::invalid_argument for a configuration that cannot work.
  explicit MarkerFramePipeline(const MarkerFrameConfig& config);

  /// Detects the markers and estimates the pose; with odom_T_camera (the
  /// camera's pose in the robot's odometry frame at the image stamp), the
  /// sighting updates the alignment. Throws std::invalid_argument when the image
  /// size disagrees with the camera's.
  ImageResult processImage(double stamp, const GrayImage& image, const CameraModel& camera,
                           const Eigen::Isometry3d* odom_T_camera);

  const AlignmentFilter& alignment() const { return filter_; }
  const Counters& counters() const { return counters_; }
  const MarkerFrameConfig& config() const { return config_; }
  /// Forgets the alignment (the counters stay).
  void reset() { filter_.reset(); }

 private:
  MarkerFrameConfig config_;
  MarkerDetector detector_;
  AlignmentFilter filter_;
  Counters counters_;
};

}  // namespace frames
}  // namespace hull_modelling
