#pragma once

// The pose perturbation used throughout the frames module: (dt, dphi) with
// t' = t + dt and R' = exp(dphi) R. Poses, informations and covariances of the
// module (BundlePose::information, AlignmentFilter::covariance) are for it.

#include <Eigen/Geometry>

namespace hull_modelling {
namespace frames {
namespace detail {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// x perturbed by d.
inline Eigen::Isometry3d perturb(const Eigen::Isometry3d& x, const Vector6d& d) {
  Eigen::Isometry3d y = x;
  y.translation() += d.head<3>();
  const double angle = d.tail<3>().norm();
  if (angle > 0) {
    y.linear() = Eigen::AngleAxisd(angle, d.tail<3>() / angle).toRotationMatrix() * x.linear();
  }
  return y;
}

/// The perturbation that takes b to a: (t_a - t_b, log(R_a R_b^T)).
inline Vector6d difference(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  Vector6d d;
  d.head<3>() = a.translation() - b.translation();
  const Eigen::AngleAxisd r(a.linear() * b.linear().transpose());
  d.tail<3>() = r.axis() * r.angle();
  return d;
}

/// The Jacobian of f (a function of a perturbation, returning a vector of Rows)
/// at zero, by central differences.
template <int Rows, typename F>
Eigen::Matrix<double, Rows, 6> numericJacobian(const F& f) {
  const double eps = 1e-7;
  Eigen::Matrix<double, Rows, 6> j;
  for (int k = 0; k < 6; ++k) {
    Vector6d d = Vector6d::Zero();
    d[k] = eps;
    j.col(k) = (f(d) - f(-d)) / (2 * eps);
  }
  return j;
}

}  // namespace detail
}  // namespace frames
}  // namespace hull_modelling
