#include "hull_modelling/fusion/beam_projection.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace hull_modelling {
namespace fusion {

double BeamSegment::distance(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d d = bottom - top;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - top).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (top + t * d - p).norm();
}

BeamProjector::BeamProjector(const frames::CameraModel& camera,
                             const Eigen::Isometry3d& camera_T_sonar, double vertical_aperture)
    : camera_(camera), camera_T_sonar_(camera_T_sonar), half_aperture_(0.5 * vertical_aperture) {
  if (!(camera.fx > 0) || !(camera.fy > 0)) {
    throw std::invalid_argument("beam projection: the camera needs positive focal lengths");
  }
  if (!(vertical_aperture > 0 && vertical_aperture < M_PI)) {
    throw std::invalid_argument("beam projection: the vertical aperture must be in (0, pi)");
  }
}

std::optional<BeamSegment> BeamProjector::project(const Eigen::Vector3d& beam, double range) const {
  if (!(range > 0) || !beam.allFinite()) return std::nullopt;
  // The beam's zero-elevation direction and the normal of the fan in its plane.
  Eigen::Vector3d d = beam;
  d.x() = 0.0;
  if (d.norm() < 1e-9) return std::nullopt;
  d.normalize();
  const Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  auto pixel = [&](double e) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector3d p =
        camera_T_sonar_ * (range * (std::cos(e) * d + std::sin(e) * n)).eval();
    if (!(p.z() > 1e-6)) return std::nullopt;
    return camera_.project(p);
  };
  const auto top = pixel(half_aperture_), bottom = pixel(-half_aperture_);
  if (!top || !bottom) return std::nullopt;
  const Eigen::Vector2d lo = top->cwiseMin(*bottom), hi = top->cwiseMax(*bottom);
  if (hi.x() < -0.5 || hi.y() < -0.5 || lo.x() > camera_.width - 0.5 ||
      lo.y() > camera_.height - 0.5) {
    return std::nullopt;
  }
  return BeamSegment{*top, *bottom};
}

std::optional<double> BeamProjector::scaleOf(const Eigen::Vector3d& feature, double range) const {
  // |s f - o|^2 = r^2:  s^2 |f|^2 - 2 s f.o + |o|^2 - r^2 = 0, the larger root.
  const Eigen::Vector3d& o = camera_T_sonar_.translation();
  const double a = feature.squaredNorm(), b = feature.dot(o), c = o.squaredNorm() - range * range;
  if (!(a > 0) || !(range > 0)) return std::nullopt;
  const double disc = b * b - a * c;
  if (disc < 0) return std::nullopt;
  const double s = (b + std::sqrt(disc)) / a;
  if (!(s > 0) || !std::isfinite(s)) return std::nullopt;
  return s;
}

Eigen::Vector2d BeamProjector::undistort(const Eigen::Vector2d& raw) const {
  if (camera_.model == frames::DistortionModel::kNone) return raw;
  return camera_.undistort({raw}).front();
}

std::vector<Match> matchReturns(const BeamProjector& projector,
                                const std::vector<AcousticReturn>& returns,
                                const std::vector<Feature>& features, double max_pixels) {
  std::vector<std::optional<BeamSegment>> segments(returns.size());
  for (size_t b = 0; b < returns.size(); ++b) {
    segments[b] = projector.project(returns[b].beam, returns[b].range);
  }
  // Each feature goes to the beam whose segment is nearest; each beam keeps the
  // feature nearest the camera.
  constexpr size_t kNone = std::numeric_limits<size_t>::max();
  std::vector<size_t> best(returns.size(), kNone);
  for (size_t f = 0; f < features.size(); ++f) {
    if (!features[f].point.allFinite() || !(features[f].point.z() > 0)) continue;
    const Eigen::Vector2d p = projector.undistort(features[f].pixel);
    size_t beam = kNone;
    double nearest = max_pixels;
    for (size_t b = 0; b < returns.size(); ++b) {
      if (!segments[b]) continue;
      const double d = segments[b]->distance(p);
      if (d <= nearest) {
        nearest = d;
        beam = b;
      }
    }
    if (beam == kNone) continue;
    if (best[beam] == kNone || features[f].point.norm() < features[best[beam]].point.norm()) {
      best[beam] = f;
    }
  }
  std::vector<Match> matches;
  for (size_t b = 0; b < returns.size(); ++b) {
    if (best[b] == kNone) continue;
    const std::optional<double> s = projector.scaleOf(features[best[b]].point, returns[b].range);
    if (s) matches.push_back(Match{b, best[b], *s});
  }
  return matches;
}

}  // namespace fusion
}  // namespace hull_modelling
