#pragma once

// Accuracy of a reconstructed mesh against the true structure of a simulated
// world, as the TSDF benches measure it: the distance of each mesh vertex near
// the structure to the structure's surface (the quays and the ground are not
// part of the ground truth, so vertices farther than 0.5 m are left out).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/mesh/closest_point.h"

namespace hull_modelling {
namespace bench {

/// Vertices farther than this from the true structure are not counted, m.
constexpr double kStructureMaxDistance = 0.5;

/// A mesh vertex near the structure: its distance to it and the closest triangle.
struct VertexError {
  double distance = 0.0;  ///< m
  uint32_t triangle = 0;  ///< of the structure mesh
};

/// The vertices of `mesh`, taken to the structure's frame by truth_T_mesh, that lie
/// within kStructureMaxDistance of the structure `truth`.
inline std::vector<VertexError> vertexErrors(
    const common::TriangleMesh& mesh, const mesh::ClosestPointQuery& truth,
    const Eigen::Isometry3d& truth_T_mesh = Eigen::Isometry3d::Identity()) {
  std::vector<VertexError> out;
  out.reserve(mesh.vertices.size());
  for (const Eigen::Vector3f& v : mesh.vertices.points) {
    const mesh::ClosestPoint c =
        truth.closest(truth_T_mesh * v.cast<double>(), kStructureMaxDistance);
    if (c.found()) out.push_back(VertexError{c.distance, c.triangle});
  }
  return out;
}

/// Mean and 95th percentile of distances (0 for none).
struct DistanceSummary {
  size_t count = 0;
  double mean = 0.0;  ///< m
  double p95 = 0.0;   ///< m
};

inline DistanceSummary summarize(const std::vector<double>& distances) {
  DistanceSummary s;
  s.count = distances.size();
  if (distances.empty()) return s;
  for (double d : distances) s.mean += d;
  s.mean /= static_cast<double>(distances.size());
  s.p95 = common::percentile(distances, 0.95);
  return s;
}

inline DistanceSummary summarize(const std::vector<VertexError>& errors) {
  std::vector<double> d;
  d.reserve(errors.size());
  for (const VertexError& e : errors) d.push_back(e.distance);
  return summarize(d);
}

}  // namespace bench
}  // namespace hull_modelling
