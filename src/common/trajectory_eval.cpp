#include "hull_modelling/common/trajectory_eval.h"

#include <cmath>
#include <vector>

namespace hull_modelling {
namespace common {

TrajectoryError absoluteTrajectoryError(const Trajectory& estimate, const Trajectory& reference,
                                        bool align, bool with_scale) {
  TrajectoryError e;
  std::vector<Eigen::Vector3d> est, ref;
  for (const StampedPose& p : estimate.poses()) {
    const auto r = reference.at(p.stamp);
    if (!r) continue;
    est.push_back(p.translation);
    ref.push_back(r->translation);
  }
  e.matched = est.size();
  if (est.empty()) return e;
  for (size_t i = 1; i < ref.size(); ++i) e.path_length += (ref[i] - ref[i - 1]).norm();
  if (align && est.size() >= 3) {
    Eigen::Matrix3Xd a(3, est.size()), b(3, ref.size());
    for (size_t i = 0; i < est.size(); ++i) {
      a.col(i) = est[i];
      b.col(i) = ref[i];
    }
    const Eigen::Matrix4d t = Eigen::umeyama(a, b, with_scale);
    e.scale = with_scale ? t.block<3, 1>(0, 0).norm() : 1.0;
    e.alignment.linear() = t.block<3, 3>(0, 0) / e.scale;
    e.alignment.translation() = t.block<3, 1>(0, 3);
  }
  double sum2 = 0.0, sum = 0.0;
  for (size_t i = 0; i < est.size(); ++i) {
    const double d =
        (e.alignment.linear() * (e.scale * est[i]) + e.alignment.translation() - ref[i]).norm();
    sum2 += d * d;
    sum += d;
    e.max = std::max(e.max, d);
  }
  e.rmse = std::sqrt(sum2 / est.size());
  e.mean = sum / est.size();
  return e;
}

}  // namespace common
}  // namespace hull_modelling
