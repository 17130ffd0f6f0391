#include "hull_modelling/frames/alignment.h"

#include <cmath>

namespace hull_modelling {
namespace frames {

namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// (t_a - t_b, log(R_a R_b^T)): the perturbation that takes b to a.
Vector6d difference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  Vector6d d;
  d.head<3>() = a.translation() - b.translation();
  const Eigen::AngleAxisd r(a.linear() * b.linear().transpose());
  d.tail<3>() = r.axis() * r.angle();
  return d;
}

Eigen::Isometry3d perturb(const Eigen::Isometry3d& x, const Vector6d& d) {
  Eigen::Isometry3d y = x;
  y.translation() += d.head<3>();
  const double angle = d.tail<3>().norm();
  if (angle > 0) {
    y.linear() = Eigen::AngleAxisd(angle, d.tail<3>() / angle).toRotationMatrix() * x.linear();
  }
  return y;
}

}  // namespace

std::string AlignmentConfig::check() const {
  if (!(time_constant > 0)) return "time_constant must be positive";
  if (!(window > 0)) return "window must be positive";
  if (max_sightings < 1) return "max_sightings must be positive";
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
  window_.clear();
  rejected_.clear();
  valid_ = false;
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
    Matrix6d j;
    const double eps = 1e-7;
    for (int k = 0; k < 6; ++k) {
      Vector6d d = Vector6d::Zero();
      d[k] = eps;
      const Vector6d plus = difference(alignment(perturb(s.pose.camera_T_hull, d)), x);
      const Vector6d minus = difference(alignment(perturb(s.pose.camera_T_hull, -d)), x);
      j.col(k) = (plus - minus) / (2 * eps);
    }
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

AlignmentFilter::Verdict AlignmentFilter::add(const Sighting& s) {
  if (!s.pose.valid) return Verdict::kInvalid;
  if (s.pose.distance > config_.max_distance) return Verdict::kTooFar;
  if (s.pose.incidence > config_.max_incidence) return Verdict::kTooOblique;
  if (valid_ && s.stamp < last_stamp_ - config_.time_jump) reset();

  Entry e;
  e.stamp = s.stamp;
  e.hull_T_odom = sightingAlignment(s, &e.information);
  if (!e.hull_T_odom.matrix().allFinite() || !e.information.allFinite()) return Verdict::kInvalid;
  last_stamp_ = std::max(last_stamp_, s.stamp);

  Verdict verdict = Verdict::kAccepted;
  if (!valid_) {
    verdict = Verdict::kRestarted;
  } else if (!consistent(e.hull_T_odom, hull_T_odom_, s.odom_T_camera)) {
    // Inconsistent with the estimate: a restart only when the last few agree.
    if (!rejected_.empty() &&
        !consistent(e.hull_T_odom, sightingAlignment(rejected_.back(), nullptr), s.odom_T_camera)) {
      rejected_.clear();
    }
    rejected_.push_back(s);
    if (static_cast<int>(rejected_.size()) < config_.restart_after) return Verdict::kInconsistent;
    window_.clear();
    for (size_t i = 0; i + 1 < rejected_.size(); ++i) {
      Entry r;
      r.stamp = rejected_[i].stamp;
      r.hull_T_odom = sightingAlignment(rejected_[i], &r.information);
      window_.push_back(r);
    }
    hull_T_odom_ = e.hull_T_odom;
    verdict = Verdict::kRestarted;
  }
  rejected_.clear();
  if (!valid_) hull_T_odom_ = e.hull_T_odom;
  window_.push_back(e);
  while (!window_.empty() && (static_cast<int>(window_.size()) > config_.max_sightings ||
                              window_.front().stamp < last_stamp_ - config_.window)) {
    window_.pop_front();
  }
  valid_ = true;
  estimate(last_stamp_);
  return verdict;
}

void AlignmentFilter::estimate(double now) {
  // Weighted least squares on the perturbations, with a Huber weight on each
  // sighting's Mahalanobis distance.
  const double huber = 3.0;
  Matrix6d h = Matrix6d::Zero();
  for (int iteration = 0; iteration < 8; ++iteration) {
    h.setZero();
    Vector6d b = Vector6d::Zero();
    for (const Entry& e : window_) {
      const double age = std::max(0.0, now - e.stamp);
      const Vector6d r = difference(e.hull_T_odom, hull_T_odom_);
      const double m = std::sqrt(std::max(0.0, r.dot(e.information * r)));
      const double w = std::exp(-age / config_.time_constant) * (m > huber ? huber / m : 1.0);
      h += w * e.information;
      b += w * e.information * r;
    }
    const Eigen::LDLT<Matrix6d> ldlt(h);
    const Vector6d delta = ldlt.solve(b);
    if (!delta.allFinite()) break;
    hull_T_odom_ = perturb(hull_T_odom_, delta);
    if (delta.head<3>().norm() < 1e-7 && delta.tail<3>().norm() < 1e-9) break;
  }
  const Matrix6d cov = h.inverse();
  covariance_ = cov.allFinite() ? cov : Matrix6d::Identity();
}

}  // namespace frames
}  // namespace hull_modelling
