#pragma once

// Simulated monocular camera: a pinhole renderer casting one ray per pixel into a
// World, with a procedural texture fixed to the surfaces and the reference AprilTag.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/frames/camera_model.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"

namespace hull_modelling {
namespace sim {

/// Calibration in the layout of sensor_msgs/CameraInfo (row-major, no distortion).
struct CameraIntrinsics {
  uint32_t width = 0;
  uint32_t height = 0;
  std::string distortion_model = "plumb_bob";
  std::vector<double> d;       ///< 5 zeros
  std::array<double, 9> k{};   ///< [fx 0 cx; 0 fy cy; 0 0 1]
  std::array<double, 9> r{};   ///< identity
  std::array<double, 12> p{};  ///< [fx 0 cx 0; 0 fy cy 0; 0 0 1 0]
};

/// A pinhole camera and its rendering. Colours are linear RGB in [0, 1].
///
/// Pixel convention of ROS/OpenCV: the centre of pixel (u, v) is at (u, v), so the
/// ray of pixel (u, v) is ((u - cx) / fx, (v - cy) / fy, 1) in the optical frame.
/// libapriltag puts pixel centres at (u + 0.5, v + 0.5): subtract 0.5 from its
/// corners (or add 0.5 to cx, cy) before comparing with this camera.
struct CameraConfig {
  int width = 640;
  int height = 480;
  double fx = 500.0;  ///< 65.2 deg horizontal, 51.3 deg vertical field of view at 640x480
  double fy = 500.0;
  double cx = 319.5;
  double cy = 239.5;
  std::string encoding = "mono8";  ///< "mono8" or "rgb8"
  double min_range = 0.05;         ///< m
  double max_range = 200.0;        ///< m; beyond it the sky (in air) or open water
  double noise_sigma = 2.0;        ///< Gaussian image noise, grey levels (0-255)
  double exposure = 1.0;           ///< linear gain before the gamma curve
  double gamma = 2.2;
  int marker_supersampling = 4;  ///< n x n samples per pixel on the marker plate (1 = off)
  int threads = 1;               ///< rows are shared among this many threads
  uint32_t texture_seed = 7;     ///< the surface pattern (keep it fixed within a world)

  // In air: the sun and the sky.
  Eigen::Vector3d sun_direction{-0.35, -0.45, 0.82};  ///< towards the sun, `earth`
  double ambient = 0.35;                              ///< share of light that is ambient
  Eigen::Vector3d sky_horizon{0.78, 0.84, 0.90};
  Eigen::Vector3d sky_zenith{0.30, 0.50, 0.85};
  Eigen::Vector3d water_body{0.02, 0.07, 0.09};  ///< water surface seen from above

  // Under water: a lamp at the camera, attenuation and backscatter towards the
  // water colour with distance. Set `underwater` for a camera below the surface.
  bool underwater = false;
  Eigen::Vector3d water_colour{0.01, 0.09, 0.11};  ///< colour of an infinitely deep view
  Eigen::Vector3d attenuation{0.40, 0.08, 0.07};   ///< per metre (red fades first)
  double turbidity = 1.0;                          ///< scales the attenuation
  double lamp_power = 6.0;    ///< irradiance at 1 m on a facing surface (sun = 1)
  double lamp_near = 0.5;     ///< m; the inverse-square falloff saturates inside it
  double downwelling = 0.05;  ///< ambient light from the surface, under water

  /// K, D, R, P for sensor_msgs/CameraInfo.
  CameraIntrinsics intrinsics() const;
  /// The camera as the core's pipelines take it (no lens distortion).
  frames::CameraModel model() const;
  /// Horizontal field of view, rad.
  double horizontalFov() const;
};

/// Pose of an optical frame (z forward, x right, y down) at `eye` looking at
/// `target`, image rows downwards (towards -up).
Eigen::Isometry3d opticalLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

/// An image as sensor_msgs/Image holds it: row-major, `step` bytes per row.
struct CameraImage {
  uint32_t width = 0;
  uint32_t height = 0;
  std::string encoding;  ///< "mono8" or "rgb8"
  uint32_t step = 0;
  std::vector<uint8_t> data;

  int channels() const { return encoding == "rgb8" ? 3 : 1; }
  uint8_t at(int u, int v, int channel = 0) const {
    return data[static_cast<size_t>(v) * step + static_cast<size_t>(u) * channels() + channel];
  }
};

/// Linear RGB albedo of a surface point: a pure function of the material, the point
/// and the normal in the frame of the part that holds it (`hull` or `earth`), so the
/// pattern is fixed to the surface. `footprint` (m per pixel, 0 = none) fades out
/// detail finer than two pixels. The marker plate is white here (see MarkerPattern).
Eigen::Vector3f surfaceAlbedo(Material material, const Eigen::Vector3d& point,
                              const Eigen::Vector3d& normal, double footprint = 0.0,
                              uint32_t seed = 7);

/// The tag pattern of a Marker (white border, black square, data bits), from libapriltag.
class MarkerPattern {
 public:
  /// Throws std::invalid_argument for a family other than tag36h11 or a bad id.
  explicit MarkerPattern(const Marker& marker);

  /// True where the tag is black at a point in the tag frame (x right, y down, metres
  /// from the centre); outside the plate (10 x 10 cells for tag36h11) it is white.
  bool isBlack(double x, double y) const;
  /// Cells across the plate (10 for tag36h11) and their side, m.
  int cells() const { return cells_; }
  double cellSize() const { return cell_size_; }
  const Eigen::Isometry3d& tagTHull() const { return tag_T_hull_; }

 private:
  int cells_ = 0;
  double cell_size_ = 0.0;
  std::vector<uint8_t> black_;  ///< cells_ x cells_, row-major, 1 = black
  Eigen::Isometry3d tag_T_hull_;
};

/// Renders camera images of the world held by a RayCaster, in the state the
/// caster was last given (structure pose, water level). Thread-safe for render().
class CameraRenderer {
 public:
  CameraRenderer(const RayCaster& caster, const CameraConfig& config);

  /// One image seen from earth_T_camera_optical (z forward, x right, y down);
  /// `seed` drives the image noise only. Deterministic for a seed and any `threads`.
  CameraImage render(const Eigen::Isometry3d& earth_T_camera_optical, uint32_t seed) const;

  /// Unit ray of an image point in the optical frame.
  Eigen::Vector3d pixelRay(double u, double v) const;
  /// Image point of a point in the optical frame; false behind the camera.
  bool project(const Eigen::Vector3d& point_optical, Eigen::Vector2d* uv) const;

  /// Linear RGB seen along a unit ray from `origin` (both in `earth`), before noise.
  Eigen::Vector3f radiance(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;
  /// The 8-bit value of a linear colour channel (exposure and gamma, no noise).
  uint8_t toneMap(double linear) const;

  const CameraConfig& config() const { return config_; }

 private:
  Eigen::Vector3f sky(const Eigen::Vector3d& direction) const;
  Eigen::Vector3f background(const Eigen::Vector3d& direction) const;
  Eigen::Vector3f shade(const RayHit& hit, const Eigen::Vector3d& direction,
                        const Eigen::Vector3f& albedo) const;
  Eigen::Vector3d localNormal(const RayHit& hit) const;
  float markerAlbedo(const RayHit& hit, const Eigen::Vector3d& origin,
                     const Eigen::Matrix3d& earth_R_optical, double u, double v) const;
  float toneValue(float linear) const;
  void renderRows(const Eigen::Isometry3d& earth_T_optical, uint32_t seed, int first, int stride,
                  CameraImage* image) const;

  const RayCaster& caster_;
  CameraConfig config_;
  MarkerPattern marker_;
  Eigen::Vector3d sun_;
  std::vector<float> tone_;  ///< 8-bit value of linear intensity i / (size - 1)
};

}  // namespace sim
}  // namespace hull_modelling
