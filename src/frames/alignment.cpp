#include "hull_modelling/frames/alignment.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/Eigenvalues>

#include "perturbation.h"

namespace hull_modelling {
namespace frames {

using detail::difference;
using detail::perturb;
using detail::Vector6d;

std::string AlignmentConfig::check() const {
  if (!(drift_translation >= 0 && drift_rotation >= 0))
    return "drift_translation and drift_rotation must be >= 0";
  if (!(max_distance > 0)) return "max_distance must be positive";
  if (!(max_incidence > 0)) return "max_incidence must be positive";
  if (!(gate_distance > 0 && gate_angle > 0))
    return "gate_distance and gate_angle must be positive";
  if (restart_after < 1) return "restart_after must be positive";
  if (!(time_jump > 0)) return "time_jump must be positive";
  return "";
}

const char* verdictName(AlignmentFilter::Verdict v) {
  using V = AlignmentFilter::Verdict;
  switch (v) {
    case V::kAccepted:
      return "accepted";
    case V::kRestarted:
      return "restarted";
    case V::kInvalid:
      return "invalid";
    case V::kTooFar:
      return "too far";
    case V::kTooOblique:
      return "too oblique";
    case V::kInconsistent:
      return "inconsistent";
  }
  return "?";
}

AlignmentFilter::AlignmentFilter(const AlignmentConfig& config) : config_(config) {
  const std::string problem = config.check();
  if (!problem.empty()) throw std::invalid_argument("alignment: " + problem);
}

void AlignmentFilter::reset() {
  rejected_.clear();
  valid_ = false;
  sightings_ = 0;
  last_stamp_ = 0.0;
  hull_T_odom_ = Eigen::Isometry3d::Identity();
  covariance_ = Matrix6d::Identity();
}

Eigen::Isometry3d AlignmentFilter::sightingAlignment(const Sighting& s, Matrix6d* information) {
  auto alignment = [&s](const Eigen::Isometry3d& camera_T_hull) {
    return (s.odom_T_camera * camera_T_hull).inverse();
  };
  const Eigen::Isometry3d x = alignment(s.pose.camera_T_hull);
  if (information) {
    // Jacobian of the alignment's perturbation by the pose's, numerically.
    const Matrix6d j = detail::numericJacobian<6>([&](const Vector6d& d) {
      return difference(alignment(perturb(s.pose.camera_T_hull, d)), x);
    });
    const Matrix6d j_inv = j.inverse();
    *information = j_inv.transpose() * s.pose.information * j_inv;
    *information = 0.5 * (*information + information->transpose()).eval();
  }
  return x;
}

bool AlignmentFilter::consistent(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                 const Eigen::Isometry3d& odom_T_camera) const {
  const Eigen::Isometry3d ca = a * odom_T_camera, cb = b * odom_T_camera;
  return (ca.translation() - cb.translation()).norm() <= config_.gate_distance &&
         Eigen::AngleAxisd(ca.linear().transpose() * cb.linear()).angle() <= config_.gate_angle;
}

Matrix6d AlignmentFilter::covarianceAt(double stamp) const {
  Matrix6d c = covariance_;
  const double dt = std::max(0.0, stamp - last_stamp_);
  c.diagonal().head<3>().array() += config_.drift_translation * config_.drift_translation * dt;
  c.diagonal().tail<3>().array() += config_.drift_rotation * config_.drift_rotation * dt;
  return c;
}

void AlignmentFilter::update(const Sighting& s) {
  Matrix6d information;
  const Eigen::Isometry3d x = sightingAlignment(s, &information);
  // A direction the corners do not fix keeps a large, finite variance.
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(information);
  const Vector6d values = eig.eigenvalues().cwiseMax(1e-6);
  Matrix6d r =
      eig.eigenvectors() * values.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  if (!valid_ || sightings_ == 0) {
    hull_T_odom_ = x;
    covariance_ = r;
  } else {
    const Matrix6d p = covarianceAt(s.stamp);
    const Vector6d innovation = difference(x, hull_T_odom_);
    // A Huber weight on the Mahalanobis distance: a sighting far off counts less.
    const double huber = 3.0;
    const double m = std::sqrt(std::max(0.0, innovation.dot((p + r).ldlt().solve(innovation))));
    if (m > huber) r *= m / huber;
    const Matrix6d k = p * (p + r).inverse();
    hull_T_odom_ = perturb(hull_T_odom_, k * innovation);
    covariance_ = (Matrix6d::Identity() - k) * p;
    covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
  }
  ++sightings_;
  last_stamp_ = std::max(last_stamp_, s.stamp);
  valid_ = true;
}

AlignmentFilter::Verdict AlignmentFilter::add(const Sighting& s) {
  if (!s.pose.valid) return Verdict::kInvalid;
  if (s.pose.distance > config_.max_distance) return Verdict::kTooFar;
  if (s.pose.incidence > config_.max_incidence) return Verdict::kTooOblique;
  if (valid_ && s.stamp < last_stamp_ - config_.time_jump) reset();
  Matrix6d information;
  const Eigen::Isometry3d x = sightingAlignment(s, &information);
  if (!x.matrix().allFinite() || !information.allFinite()) return Verdict::kInvalid;

  if (!valid_) {
    update(s);
    return Verdict::kRestarted;
  }
  if (consistent(x, hull_T_odom_, s.odom_T_camera)) {
    rejected_.clear();
    update(s);
    return Verdict::kAccepted;
  }
  // Inconsistent with the estimate: a restart only when the last few agree.
  if (!rejected_.empty() &&
      !consistent(x, sightingAlignment(rejected_.back(), nullptr), s.odom_T_camera)) {
    rejected_.clear();
  }
  rejected_.push_back(s);
  if (static_cast<int>(rejected_.size()) < config_.restart_after) return Verdict::kInconsistent;
  const std::deque<Sighting> fresh = std::move(rejected_);
  reset();
  for (const Sighting& r : fresh) update(r);
  return Verdict::kRestarted;
}

}  // namespace frames
}  // namespace hull_modelling
