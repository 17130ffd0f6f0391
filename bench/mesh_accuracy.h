#pragma once

// Accuracy of a reconstructed mesh against the true structure of a simulated
// world, as the TSDF benches measure it: the distance of each mesh vertex near
// the structure to the structure's surface (the quays and the ground are not
// part of the ground truth, so vertices farther than 0.5 m, or nearer to them,
// are left out).

#include <algorithm>
#include <cstdint>
#include <vector>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/sim/world.h"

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
/// within kStructureMaxDistance of the structure `truth` and, given
/// `surroundings` (in the same frame), closer to the structure than to them (the
/// ground at the foot of a tank is not an error of its wall).
inline std::vector<VertexError> vertexErrors(
    const common::TriangleMesh& mesh, const mesh::ClosestPointQuery& truth,
    const Eigen::Isometry3d& truth_T_mesh = Eigen::Isometry3d::Identity(),
    const mesh::ClosestPointQuery* surroundings = nullptr) {
  std::vector<VertexError> out;
  out.reserve(mesh.vertices.size());
  for (const Eigen::Vector3f& v : mesh.vertices.points) {
    const Eigen::Vector3d p = truth_T_mesh * v.cast<double>();
    const mesh::ClosestPoint c = truth.closest(p, kStructureMaxDistance);
    if (!c.found()) continue;
    if (surroundings != nullptr && surroundings->closest(p, c.distance).found()) continue;
    out.push_back(VertexError{c.distance, c.triangle});
  }
  return out;
}

/// Per triangle of `mesh`: whether it belongs to a part (a set of triangles
/// joined by shared vertices) thinner than `thickness` m across its thinnest
/// principal axis, as railings, posts and stair treads are: a TSDF of voxels that
/// size cannot represent them.
inline std::vector<bool> thinTriangles(const common::TriangleMesh& mesh, float thickness) {
  const size_t nv = mesh.vertices.size();
  std::vector<uint32_t> parent(nv);
  for (uint32_t i = 0; i < nv; ++i) parent[i] = i;
  const auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  // Each part's vertex moments, then its extent along its thinnest axis.
  struct Moments {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    double n = 0.0;
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    double lo = 1e300, hi = -1e300;
  };
  std::vector<Moments> parts(nv);
  for (uint32_t i = 0; i < nv; ++i) {
    const Eigen::Vector3d p = mesh.vertices.points[i].cast<double>();
    Moments& m = parts[find(i)];
    m.sum += p;
    m.outer += p * p.transpose();
    m.n += 1.0;
  }
  for (Moments& m : parts) {
    if (m.n == 0.0) continue;
    const Eigen::Vector3d mean = m.sum / m.n;
    const Eigen::Matrix3d cov = m.outer / m.n - mean * mean.transpose();
    m.axis = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
  }
  for (uint32_t i = 0; i < nv; ++i) {
    Moments& m = parts[find(i)];
    const double x = m.axis.dot(mesh.vertices.points[i].cast<double>());
    m.lo = std::min(m.lo, x);
    m.hi = std::max(m.hi, x);
  }
  std::vector<bool> thin(mesh.triangles.size());
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Moments& m = parts[find(mesh.triangles[t][0])];
    thin[t] = m.hi - m.lo < thickness;
  }
  return thin;
}

/// The world's surroundings (quays, ground) in `hull`, the structure at rest.
inline common::TriangleMesh surroundingsInHull(const sim::World& world) {
  common::TriangleMesh m = world.surroundings.mesh;
  const Eigen::Isometry3d hull_T_earth = world.earth_T_hull.inverse();
  for (Eigen::Vector3f& v : m.vertices.points) v = (hull_T_earth * v.cast<double>()).cast<float>();
  return m;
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
