#pragma once

// Trajectory accuracy against a reference, as evo computes it.

#include <Eigen/Geometry>

#include "hull_modelling/common/trajectory.h"

namespace hull_modelling {
namespace common {

struct TrajectoryError {
  size_t matched = 0;  ///< estimate poses with a reference pose at their stamp
  double rmse = 0.0;   ///< absolute trajectory error (translation), m
  double mean = 0.0;
  double max = 0.0;
  double path_length = 0.0;  ///< of the reference over the matched span, m
  Eigen::Isometry3d alignment = Eigen::Isometry3d::Identity();  ///< reference_T_estimate
  double scale = 1.0;  ///< of the similarity alignment: reference = scale R estimate + t
};

/// Absolute trajectory error after the rigid (SE(3), no scale) alignment that
/// minimises it (Umeyama). Reference poses are interpolated at the estimate's
/// stamps; estimate poses outside the reference's span are ignored. With
/// `align` false the two are compared as they are; `with_scale` fits a scale too
/// (Sim(3), for a trajectory known up to scale, as monocular odometry gives).
TrajectoryError absoluteTrajectoryError(const Trajectory& estimate, const Trajectory& reference,
                                        bool align = true, bool with_scale = false);

}  // namespace common
}  // namespace hull_modelling
