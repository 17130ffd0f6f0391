#include "hull_modelling/mesh/completeness.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "hull_modelling/common/cell_key.h"
#include "hull_modelling/mesh/closest_point.h"

namespace hull_modelling {
namespace mesh {

std::vector<SurfaceSample> sampleSurface(const common::TriangleMesh& mesh, float spacing,
                                         uint32_t seed) {
  if (!(spacing > 0.0f)) throw std::invalid_argument("sampleSurface: spacing must be > 0");
  mesh.validate();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  const float per_m2 = 1.0f / (spacing * spacing);
  const auto& v = mesh.vertices.points;
  std::vector<SurfaceSample> out;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector3f &a = v[tri[0]], &b = v[tri[1]], &c = v[tri[2]];
    const float expected = 0.5f * (b - a).cross(c - a).norm() * per_m2;
    if (!std::isfinite(expected)) continue;
    const float whole = std::floor(expected);
    const int n = static_cast<int>(whole) + (uniform(rng) < expected - whole ? 1 : 0);
    for (int k = 0; k < n; ++k) {
      // Uniform on the triangle: sqrt of the first coordinate.
      const float s = std::sqrt(uniform(rng)), r = uniform(rng);
      out.push_back(
          SurfaceSample{a + s * (1.0f - r) * (b - a) + s * r * (c - a), static_cast<uint32_t>(t)});
    }
  }
  return out;
}

SeenSurface::SeenSurface(const common::TriangleMesh& reference, float spacing, float radius,
                         uint32_t seed)
    : radius_(radius), cell_(2.0f * radius) {
  if (!(radius > 0.0f)) throw std::invalid_argument("SeenSurface: radius must be > 0");
  samples_ = sampleSurface(reference, spacing, seed);
  for (uint32_t i = 0; i < samples_.size(); ++i) {
    const Eigen::Vector3i c = (samples_[i].point / cell_).array().floor().cast<int>();
    cells_[common::cellKey(c)].push_back(i);
  }
}

void SeenSurface::add(const Eigen::Vector3f& point, float range) {
  if (!point.allFinite() || !std::isfinite(range) || !(point.cwiseAbs().maxCoeff() < 1e5f)) return;
  // The cells (side 2 radius) that the cube of half-side radius around the point touches.
  const Eigen::Vector3f lo = point / cell_ - Eigen::Vector3f::Constant(0.5f);
  const Eigen::Vector3i first = lo.array().floor().cast<int>();
  const Eigen::Vector3i last = (lo.array() + 1.0f).floor().cast<int>();
  const float r2 = radius_ * radius_;
  Eigen::Vector3i c;
  for (c.x() = first.x(); c.x() <= last.x(); ++c.x()) {
    for (c.y() = first.y(); c.y() <= last.y(); ++c.y()) {
      for (c.z() = first.z(); c.z() <= last.z(); ++c.z()) {
        const auto it = cells_.find(common::cellKey(c));
        if (it == cells_.end()) continue;
        for (uint32_t i : it->second) {
          SurfaceSample& s = samples_[i];
          if (range < s.range && (s.point - point).squaredNorm() <= r2) s.range = range;
        }
      }
    }
  }
}

size_t SeenSurface::seenCount() const {
  size_t n = 0;
  for (const SurfaceSample& s : samples_) n += std::isfinite(s.range);
  return n;
}

std::vector<SurfaceSample> SeenSurface::seenSamples() const {
  std::vector<SurfaceSample> out;
  for (const SurfaceSample& s : samples_) {
    if (std::isfinite(s.range)) out.push_back(s);
  }
  return out;
}

std::vector<RangeBand> completenessByRange(const std::vector<SurfaceSample>& seen,
                                           const common::TriangleMesh& model, float tolerance,
                                           const std::vector<float>& band_edges,
                                           const Eigen::Isometry3d& reference_T_model) {
  std::vector<RangeBand> bands;
  for (size_t i = 0; i + 1 < band_edges.size(); ++i) {
    if (!(band_edges[i] < band_edges[i + 1])) {
      throw std::invalid_argument("completenessByRange: band edges must increase");
    }
    bands.push_back(RangeBand{band_edges[i], band_edges[i + 1]});
  }
  RangeBand all{0.0f, std::numeric_limits<float>::infinity()};
  std::vector<double> d(seen.size(), std::numeric_limits<double>::infinity());
  if (!model.triangles.empty()) {
    common::TriangleMesh moved = model;
    for (Eigen::Vector3f& p : moved.vertices.points) {
      p = (reference_T_model * p.cast<double>()).cast<float>();
    }
    std::vector<Eigen::Vector3f> points;
    points.reserve(seen.size());
    for (const SurfaceSample& s : seen) points.push_back(s.point);
    d = ClosestPointQuery(moved).distances(points, tolerance);
  }
  for (size_t i = 0; i < seen.size(); ++i) {
    const bool covered = d[i] <= tolerance;
    ++all.seen;
    all.covered += covered;
    for (RangeBand& b : bands) {
      if (seen[i].range >= b.min_range && seen[i].range < b.max_range) {
        ++b.seen;
        b.covered += covered;
      }
    }
  }
  bands.push_back(all);
  return bands;
}

}  // namespace mesh
}  // namespace hull_modelling
