#include "hull_modelling/frames/camera_model.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/calib3d.hpp>

namespace hull_modelling {
namespace frames {

CameraModel CameraModel::fromCameraInfo(uint32_t width, uint32_t height,
                                        const std::string& distortion_model,
                                        const std::vector<double>& d, const double k[9]) {
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = k[0];
  c.fy = k[4];
  c.cx = k[2];
  c.cy = k[5];
  if (!(c.fx > 0 && c.fy > 0 && std::isfinite(c.cx) && std::isfinite(c.cy))) {
    throw std::invalid_argument("camera_info has no valid K (fx and fy must be positive)");
  }
  c.d = d;
  for (double v : d) {
    if (!std::isfinite(v)) throw std::invalid_argument("camera_info D holds a non-finite value");
  }
  const bool zero = std::all_of(d.begin(), d.end(), [](double v) { return v == 0.0; });
  if (distortion_model == "plumb_bob") {
    if (d.size() != 4 && d.size() != 5 && !d.empty()) {
      throw std::invalid_argument("plumb_bob needs 5 distortion coefficients, got " +
                                  std::to_string(d.size()));
    }
    c.model = zero ? DistortionModel::kNone : DistortionModel::kPlumbBob;
  } else if (distortion_model == "rational_polynomial") {
    if (d.size() != 8 && !d.empty()) {
      throw std::invalid_argument("rational_polynomial needs 8 distortion coefficients, got " +
                                  std::to_string(d.size()));
    }
    c.model = zero ? DistortionModel::kNone : DistortionModel::kRationalPolynomial;
  } else if (distortion_model == "equidistant" || distortion_model == "fisheye") {
    if (d.size() != 4) {
      throw std::invalid_argument("equidistant needs 4 distortion coefficients, got " +
                                  std::to_string(d.size()));
    }
    c.model = DistortionModel::kEquidistant;
  } else if (distortion_model.empty() && zero) {
    c.model = DistortionModel::kNone;
  } else {
    throw std::invalid_argument("unknown distortion model '" + distortion_model +
                                "' (plumb_bob, rational_polynomial or equidistant)");
  }
  if (c.model == DistortionModel::kNone) c.d.clear();
  return c;
}

std::vector<Eigen::Vector2d> CameraModel::undistort(const std::vector<Eigen::Vector2d>& raw) const {
  if (model == DistortionModel::kNone || raw.empty()) return raw;
  std::vector<cv::Point2d> in(raw.size()), out;
  for (size_t i = 0; i < raw.size(); ++i) in[i] = cv::Point2d(raw[i].x(), raw[i].y());
  const cv::Matx33d k(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  if (model == DistortionModel::kEquidistant) {
    cv::fisheye::undistortPoints(in, out, k, cv::Vec4d(d[0], d[1], d[2], d[3]), cv::noArray(), k);
  } else {
    cv::undistortPoints(
        in, out, k, d, cv::noArray(), k,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-9));
  }
  std::vector<Eigen::Vector2d> result(out.size());
  for (size_t i = 0; i < out.size(); ++i) result[i] = Eigen::Vector2d(out[i].x, out[i].y);
  return result;
}

GrayImage toGray(uint32_t width, uint32_t height, const std::string& encoding, uint32_t step,
                 const uint8_t* data, size_t size, bool big_endian) {
  int channels = 0, bytes = 1;
  int r = 0, g = 0, b = 0;  // channel offsets of a colour image
  if (encoding == "mono8" || encoding == "8UC1") {
    channels = 1;
  } else if (encoding == "mono16" || encoding == "16UC1") {
    channels = 1;
    bytes = 2;
  } else if (encoding == "rgb8" || encoding == "rgba8") {
    channels = encoding == "rgb8" ? 3 : 4;
    r = 0, g = 1, b = 2;
  } else if (encoding == "bgr8" || encoding == "bgra8") {
    channels = encoding == "bgr8" ? 3 : 4;
    r = 2, g = 1, b = 0;
  } else {
    throw std::invalid_argument("unsupported image encoding '" + encoding +
                                "' (mono8, mono16, rgb8, bgr8, rgba8, bgra8)");
  }
  if (width == 0 || height == 0) throw std::invalid_argument("empty image");
  const size_t row = static_cast<size_t>(width) * channels * bytes;
  if (step < row) {
    throw std::invalid_argument("image step " + std::to_string(step) + " is shorter than a row (" +
                                std::to_string(row) + " bytes)");
  }
  if (data == nullptr || size < static_cast<size_t>(height) * step) {
    throw std::invalid_argument("image data holds " + std::to_string(size) + " bytes, " +
                                std::to_string(static_cast<size_t>(height) * step) + " expected");
  }
  GrayImage out;
  out.width = static_cast<int>(width);
  out.height = static_cast<int>(height);
  out.data.resize(static_cast<size_t>(width) * height);
  for (uint32_t v = 0; v < height; ++v) {
    const uint8_t* in = data + static_cast<size_t>(v) * step;
    uint8_t* o = out.data.data() + static_cast<size_t>(v) * width;
    if (bytes == 2) {
      for (uint32_t u = 0; u < width; ++u) o[u] = in[2 * u + (big_endian ? 0 : 1)];
    } else if (channels == 1) {
      std::copy(in, in + width, o);
    } else {
      for (uint32_t u = 0; u < width; ++u) {
        const uint8_t* p = in + static_cast<size_t>(u) * channels;
        // ITU-R BT.601 luma, as OpenCV's cvtColor.
        o[u] = static_cast<uint8_t>((299 * p[r] + 587 * p[g] + 114 * p[b] + 500) / 1000);
      }
    }
  }
  return out;
}

}  // namespace frames
}  // namespace hull_modelling
