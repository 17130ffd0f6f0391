#pragma once

// Exact ray-mesh intersection and occlusion queries against a triangle mesh
// (Embree 3, watertight tests).

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace mesh {

struct MeshHit {
  double distance = std::numeric_limits<double>::infinity();  ///< along the unit ray, m
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  /// Unit geometric normal of the triangle hit, turned to face the ray's origin.
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  uint32_t triangle = 0;
  bool found() const { return distance < std::numeric_limits<double>::infinity(); }
};

/// A bounding-volume hierarchy over a copy of the mesh's triangles, for rays.
/// Thread-safe for queries.
class RayQuery {
 public:
  /// Throws std::invalid_argument when the mesh has no triangles, FormatError
  /// when a triangle refers to a missing vertex.
  explicit RayQuery(const common::TriangleMesh& mesh);
  ~RayQuery();
  RayQuery(const RayQuery&) = delete;
  RayQuery& operator=(const RayQuery&) = delete;

  /// The first hit along origin + t * direction for t in (t_min, t_max);
  /// `direction` need not be unit (distances are in its units). Not found for a
  /// non-finite ray.
  MeshHit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                    double t_min = 0.0,
                    double t_max = std::numeric_limits<double>::infinity()) const;

  /// For each target, whether the segment from `origin` to it is blocked by the
  /// mesh, the last `margin` m before the target excluded (so that the target's
  /// own surface does not count); a target within `margin` of the origin is
  /// never blocked. Rays are traced in coherent batches.
  void occluded(const Eigen::Vector3f& origin, const std::vector<Eigen::Vector3f>& targets,
                float margin, std::vector<uint8_t>* blocked) const;

  size_t triangleCount() const { return triangles_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  size_t triangles_ = 0;
};

}  // namespace mesh
}  // namespace hull_modelling
