#pragma once

// Exact closest-point queries against a triangle mesh (Embree 3 BVH point queries).

#include <limits>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace mesh {

struct ClosestPoint {
  double distance = std::numeric_limits<double>::infinity();  ///< m; infinity when none found
  Eigen::Vector3d point = Eigen::Vector3d::Zero();            ///< closest point on the mesh
  uint32_t triangle = 0;                                      ///< index of its triangle
  bool found() const { return distance < std::numeric_limits<double>::infinity(); }
};

/// The closest point of triangle abc to p (exact, in double precision).
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// A bounding-volume hierarchy over a copy of the mesh's triangles; queries are
/// exact point-to-triangle distances and thread-safe.
class ClosestPointQuery {
 public:
  /// Throws std::invalid_argument when the mesh has no triangles, FormatError
  /// when a triangle refers to a missing vertex.
  explicit ClosestPointQuery(const common::TriangleMesh& mesh);
  ~ClosestPointQuery();
  ClosestPointQuery(const ClosestPointQuery&) = delete;
  ClosestPointQuery& operator=(const ClosestPointQuery&) = delete;

  /// The closest point within max_distance (not found beyond it).
  ClosestPoint closest(const Eigen::Vector3d& p,
                       double max_distance = std::numeric_limits<double>::infinity()) const;

  /// Distances of many points (infinity beyond max_distance or for a non-finite
  /// point), on `threads` threads (0: one per core).
  std::vector<double> distances(const std::vector<Eigen::Vector3f>& points,
                                double max_distance = std::numeric_limits<double>::infinity(),
                                int threads = 0) const;

  size_t triangleCount() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mesh
}  // namespace hull_modelling
