#pragma once

// Monocular visual odometry: ORB features (after CLAHE contrast enhancement
// when asked), an essential-matrix initialisation with a parallax check,
// tracking by PnP against the triangulated map points found around their
// predicted pixels, keyframes whose unmatched features are triangulated
// against the last keyframe, and a local bundle adjustment (Ceres) over the
// last keyframes. Poses and points are up to an unknown scale (the first map's
// median depth is 1); when tracking fails for a few frames in a row the map
// starts again, with a new map id, from where the camera is then.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/frames/camera_model.h"

namespace hull_modelling {
namespace fusion {

struct MonoOdometryConfig {
  // Features.
  int features = 1000;        ///< ORB features per image
  double scale_factor = 1.2;  ///< of the ORB pyramid
  int levels = 8;             ///< of the ORB pyramid
  bool clahe = true;          ///< contrast enhancement first (underwater images)
  double clahe_clip = 2.0;
  int clahe_tiles = 8;  ///< tiles across the image (and down)
  // Matching.
  int max_hamming = 64;         ///< largest descriptor distance of a match
  double ratio = 0.85;          ///< best over second best distance, at most
  double search_radius = 24.0;  ///< px around a map point's predicted pixel
  // Initialisation.
  double init_min_parallax = 12.0;  ///< px, median feature displacement
  double init_min_angle = 1.0;      ///< deg, median triangulation angle
  int init_min_points = 60;         ///< triangulated points
  // Tracking.
  double reprojection_px = 2.0;  ///< inlier threshold
  int min_tracked = 25;          ///< PnP inliers for a pose
  int lost_frames = 3;           ///< failed frames in a row that start a new map
  // Keyframes and the local bundle adjustment.
  double keyframe_ratio = 0.6;   ///< a keyframe when fewer points than this share of the last's
  int keyframe_max_gap = 10;     ///< frames, at most, between keyframes
  double min_point_angle = 1.0;  ///< deg, triangulation angle of a new point
  int window = 5;                ///< keyframes adjusted (the two oldest held fixed)
  int ba_iterations = 10;
  int max_keyframes = 10;  ///< kept for the local map (older ones are dropped)

  /// Throws std::invalid_argument naming the first bad value.
  void validate() const;
};

enum class TrackingState { kInitializing, kTracking, kLost };

/// A map point seen in a frame: its position in the camera optical frame (up to
/// scale) and the raw pixel of its feature.
struct TrackedFeature {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  uint64_t id = 0;
};

struct MonoFrame {
  TrackingState state = TrackingState::kInitializing;
  bool has_pose = false;
  /// The camera in the map's frame (its first keyframe), up to scale.
  Eigen::Isometry3d world_T_camera = Eigen::Isometry3d::Identity();
  uint32_t map_id = 0;    ///< 0 before the first map; one more at each new map
  bool new_map = false;   ///< this frame initialised the map `map_id`
  bool keyframe = false;  ///< this frame became a keyframe
  size_t keypoints = 0;   ///< features detected
  size_t tracked = 0;     ///< map points matched (PnP inliers)
  std::vector<TrackedFeature> features;
};

class MonoOdometry {
 public:
  /// Throws std::invalid_argument for a bad config or a camera without size or
  /// focal lengths.
  explicit MonoOdometry(const frames::CameraModel& camera,
                        const MonoOdometryConfig& config = MonoOdometryConfig());
  ~MonoOdometry();
  MonoOdometry(const MonoOdometry&) = delete;
  MonoOdometry& operator=(const MonoOdometry&) = delete;

  /// Tracks one image (the camera's size). Throws std::invalid_argument for an
  /// image of another size.
  MonoFrame track(const frames::GrayImage& image, double stamp);
  /// Forgets the map; the next image starts an initialisation (the map id goes on).
  void reset();

  const MonoOdometryConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fusion
}  // namespace hull_modelling
