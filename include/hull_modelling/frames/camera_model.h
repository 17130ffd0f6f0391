#pragma once

// A calibrated camera as sensor_msgs/CameraInfo describes it, and the grey
// images the marker detector works on.

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hull_modelling {
namespace frames {

enum class DistortionModel {
  kNone,
  kPlumbBob,            ///< k1 k2 p1 p2 [k3]
  kRationalPolynomial,  ///< k1 k2 p1 p2 k3 k4 k5 k6
  kEquidistant,         ///< fisheye k1 k2 k3 k4
};

/// Pinhole camera with lens distortion. Pixel convention of ROS and OpenCV: the
/// centre of pixel (u, v) is at (u, v).
struct CameraModel {
  uint32_t width = 0;
  uint32_t height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  DistortionModel model = DistortionModel::kNone;
  std::vector<double> d;

  /// From CameraInfo's fields (K row-major). "fisheye" is read as equidistant.
  /// Throws std::invalid_argument for an unknown model, a D of the wrong length,
  /// or a K without positive focal lengths.
  static CameraModel fromCameraInfo(uint32_t width, uint32_t height,
                                    const std::string& distortion_model,
                                    const std::vector<double>& d, const double k[9]);

  /// The undistorted image points of raw image points (the same K, no distortion).
  std::vector<Eigen::Vector2d> undistort(const std::vector<Eigen::Vector2d>& raw) const;
  /// A size, finite positive focal lengths and a finite principal point.
  bool valid() const {
    return width > 0 && height > 0 && fx > 0 && fy > 0 && std::isfinite(fx) && std::isfinite(fy) &&
           std::isfinite(cx) && std::isfinite(cy);
  }
  /// Image point of a point in the optical frame (z forward), without distortion.
  Eigen::Vector2d project(const Eigen::Vector3d& point) const {
    return {fx * point.x() / point.z() + cx, fy * point.y() / point.z() + cy};
  }
};

/// A tightly packed 8-bit grey image.
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> data;  ///< width * height bytes, row-major
};

/// The grey image of a sensor_msgs/Image buffer: mono8, rgb8, bgr8, rgba8, bgra8
/// or mono16 (the high byte). Throws std::invalid_argument for another encoding,
/// a step shorter than a row or a buffer shorter than height * step.
GrayImage toGray(uint32_t width, uint32_t height, const std::string& encoding, uint32_t step,
                 const uint8_t* data, size_t size, bool big_endian = false);

}  // namespace frames
}  // namespace hull_modelling
