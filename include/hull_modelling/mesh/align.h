#pragma once

// Robust point-to-plane ICP of a point cloud to a triangle mesh.
//
// Correspondences are exact closest points on the mesh (ClosestPointQuery);
// residuals are taken along the normal of the triangle found and weighted by a
// Cauchy or Huber kernel. The cloud is subsampled (voxel grid, then at most
// `max_points` per level) and registered coarse to fine. When the starting pose
// is far off (few points near the mesh), a coarse step first moves the cloud's
// centroid onto the model's, tries rotations about the model's z axis through
// it (a short ICP from each) and keeps the candidate that puts most points
// within one coarse voxel of the mesh; ties go to the given orientation, so a
// mirror-symmetric hull keeps the side it was given.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/mesh/closest_point.h"

namespace hull_modelling {
namespace mesh {

enum class RobustKernel { kCauchy, kHuber };

/// "cauchy" or "huber"; throws std::invalid_argument otherwise.
RobustKernel parseRobustKernel(const std::string& name);

struct AlignConfig {
  /// Voxel sizes of the levels, coarse to fine (m); empty: the model's bounding
  /// box diagonal divided by 100, 300 and 1000.
  std::vector<double> voxel_sizes;
  size_t max_points = 20000;  ///< points used per level (after the voxel grid)
  int max_iterations = 30;    ///< per level
  /// A level's correspondences are dropped beyond this many voxel sizes.
  double correspondence_factor = 10.0;
  /// Never accept correspondences farther than this (m); 0: no limit.
  double max_correspondence_distance = 0.0;
  /// Floor of the correspondence distance of the finest level (m).
  double min_correspondence_distance = 0.05;
  RobustKernel kernel = RobustKernel::kCauchy;
  /// Kernel scale, in voxel sizes of the level (floored at 1 cm).
  double kernel_factor = 2.0;
  double convergence_translation = 1e-5;  ///< m, per iteration
  double convergence_rotation = 1e-6;     ///< rad, per iteration

  /// Coarse step: run when fewer than this fraction of the points lie within the
  /// coarsest level's correspondence distance of the mesh at the start.
  bool coarse = true;
  double coarse_trigger_fraction = 0.5;
  int coarse_yaw_steps = 12;  ///< rotations tried about z (every 360/steps degrees)

  int threads = 0;  ///< 0: one per core
  uint32_t seed = 1;
};

/// Throws std::invalid_argument naming the first bad value.
void validateConfig(const AlignConfig& config);

struct AlignResult {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  ///< model_T_cloud
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();      ///< after the coarse step
  double rms = 0.0;  ///< m, point-to-mesh distances of the inliers of the finest level
  double inlier_fraction =
      0.0;                   ///< of the finest level's sample, within its correspondence distance
  int iterations = 0;        ///< over all levels
  bool converged = false;    ///< the finest level stopped before max_iterations
  bool coarse_used = false;  ///< the coarse step ran
  double initial_fraction = 0.0;  ///< points near the mesh at the given initial pose
  size_t points_used = 0;         ///< size of the finest level's sample
};

/// Aligns `points` (in the cloud's frame) to the mesh that `query` was built on:
/// returns model_T_cloud, starting from `initial`. Throws std::invalid_argument
/// when there are no finite points or the mesh does not match the query.
/// `progress(done, total)` is called after each iteration.
AlignResult alignToMesh(const std::vector<Eigen::Vector3f>& points,
                        const common::TriangleMesh& mesh, const ClosestPointQuery& query,
                        const Eigen::Isometry3d& initial = Eigen::Isometry3d::Identity(),
                        const AlignConfig& config = AlignConfig(),
                        const std::function<void(size_t, size_t)>& progress = nullptr);

/// Roll, pitch, yaw (rad) of a rotation R = Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Vector3d rollPitchYaw(const Eigen::Matrix3d& rotation);
/// The rotation Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Matrix3d fromRollPitchYaw(double roll, double pitch, double yaw);

}  // namespace mesh
}  // namespace hull_modelling
