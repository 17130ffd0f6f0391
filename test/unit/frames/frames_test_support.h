#pragma once

// Synthetic views of planar markers for the frames tests: each pixel is
// supersampled along its ray (through a distortion model when given) onto the
// marker planes, with the tag patterns of the simulator.

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "hull_modelling/frames/camera_model.h"
#include "hull_modelling/frames/marker_pose.h"
#include "hull_modelling/sim/camera.h"

namespace hull_modelling {
namespace test {

/// The optical frame at `eye` looking at `target`, rows downwards.
inline Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  return sim::opticalLookAt(eye, target);
}

inline frames::CameraModel pinhole(int width, int height, double f) {
  frames::CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = f;
  c.cx = 0.5 * (width - 1);
  c.cy = 0.5 * (height - 1);
  return c;
}

/// Grey view of the markers from hull_T_camera (optical), grey 128 elsewhere,
/// white plates (10/8 of the tag side) around the tags, as a camera sees it:
/// light averaged over each pixel, then the sRGB-like gamma 2.2; Gaussian noise.
inline frames::GrayImage renderMarkers(const std::vector<frames::MarkerSpec>& markers,
                                       const frames::CameraModel& camera,
                                       const Eigen::Isometry3d& hull_T_camera, double noise = 1.0,
                                       int samples = 3, uint32_t seed = 1) {
  std::vector<sim::MarkerPattern> patterns;
  for (const frames::MarkerSpec& m : markers) {
    sim::Marker s;
    s.family = m.family;
    s.id = m.id;
    s.size = m.size;
    patterns.emplace_back(s);
  }
  const int w = camera.width, h = camera.height;
  // The unit ray of each sub-sample, through the inverse distortion when there is one.
  std::vector<cv::Point2d> raw;
  raw.reserve(static_cast<size_t>(w) * h * samples * samples);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      for (int a = 0; a < samples; ++a) {
        for (int b = 0; b < samples; ++b) {
          raw.emplace_back(u - 0.5 + (b + 0.5) / samples, v - 0.5 + (a + 0.5) / samples);
        }
      }
    }
  }
  std::vector<cv::Point2d> normalized;
  const cv::Matx33d k(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  if (camera.model == frames::DistortionModel::kEquidistant) {
    cv::fisheye::undistortPoints(raw, normalized, k,
                                 cv::Vec4d(camera.d[0], camera.d[1], camera.d[2], camera.d[3]));
  } else if (camera.model == frames::DistortionModel::kNone) {
    normalized.resize(raw.size());
    for (size_t i = 0; i < raw.size(); ++i) {
      normalized[i] =
          cv::Point2d((raw[i].x - camera.cx) / camera.fx, (raw[i].y - camera.cy) / camera.fy);
    }
  } else {
    cv::undistortPoints(
        raw, normalized, k, camera.d, cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 1e-10));
  }
  std::vector<Eigen::Isometry3d> tag_T_camera;
  for (const frames::MarkerSpec& m : markers) {
    tag_T_camera.push_back(m.hull_T_tag.inverse() * hull_T_camera);
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise);
  frames::GrayImage image;
  image.width = w;
  image.height = h;
  image.data.resize(static_cast<size_t>(w) * h);
  size_t i = 0;
  for (int p = 0; p < w * h; ++p) {
    double sum = 0.0;
    for (int s = 0; s < samples * samples; ++s, ++i) {
      const Eigen::Vector3d ray(normalized[i].x, normalized[i].y, 1.0);
      double value = 128.0, depth = std::numeric_limits<double>::infinity();
      for (size_t m = 0; m < markers.size(); ++m) {
        const Eigen::Vector3d o = tag_T_camera[m].translation();
        const Eigen::Vector3d d = tag_T_camera[m].linear() * ray;
        if (std::abs(d.z()) < 1e-12) continue;
        const double t = -o.z() / d.z();
        if (!(t > 0 && t < depth)) continue;
        const Eigen::Vector3d q = o + t * d;
        const double half = 0.5 * markers[m].size * 10.0 / 8.0;
        if (std::abs(q.x()) > half || std::abs(q.y()) > half) continue;
        depth = t;
        value = patterns[m].isBlack(q.x(), q.y()) ? 20.0 : 235.0;
      }
      sum += std::pow(value / 255.0, 2.2);
    }
    const double g = 255.0 * std::pow(sum / (samples * samples), 1.0 / 2.2) + gauss(rng);
    image.data[p] = static_cast<uint8_t>(std::clamp(std::round(g), 0.0, 255.0));
  }
  return image;
}

/// Rotation angle between two poses, rad.
inline double angleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

}  // namespace test
}  // namespace hull_modelling
