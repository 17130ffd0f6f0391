#pragma once

// Completeness of a model against a reference surface: the reference sampled
// uniformly over its area, the part of it that the measurements reached (the
// samples within a radius of a measured point), and the share of that part
// within a tolerance of the model, by the range it was seen from.

#include <cstdint>
#include <limits>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace mesh {

struct SurfaceSample {
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  uint32_t triangle = 0;  ///< of the reference mesh
  /// The least range a measurement near it was taken from, m (infinity: unseen).
  float range = std::numeric_limits<float>::infinity();
};

/// Points spread uniformly over the mesh's area, one per spacing^2 on average
/// (a per-triangle count with random rounding, uniform barycentric positions),
/// the same for a seed. Throws std::invalid_argument for a spacing <= 0.
std::vector<SurfaceSample> sampleSurface(const common::TriangleMesh& mesh, float spacing,
                                         uint32_t seed = 1);

class SeenSurface {
 public:
  /// Samples `reference` every `spacing` m (sampleSurface); a sample is seen once
  /// a measured point lies within `radius` m of it (by default 5 cm, as the TSDF
  /// benches count it: a wider radius also counts the faces beside an edge that
  /// no return fell on). Throws std::invalid_argument for a spacing or radius <= 0.
  SeenSurface(const common::TriangleMesh& reference, float spacing = 0.05f, float radius = 0.05f,
              uint32_t seed = 1);

  /// A measured point in the reference's frame, taken from `range` m.
  /// Non-finite points and points away from the reference are ignored.
  void add(const Eigen::Vector3f& point, float range);

  size_t sampleCount() const { return samples_.size(); }
  size_t seenCount() const;
  /// The samples that were seen, with the least range they were seen from.
  std::vector<SurfaceSample> seenSamples() const;

 private:
  float radius_;
  float cell_;  ///< side of the cells the samples are kept in: 2 radius
  std::vector<SurfaceSample> samples_;
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;  ///< common::cellKey -> samples
};

struct RangeBand {
  float min_range = 0.0f, max_range = 0.0f;  ///< m, [min, max)
  size_t seen = 0;                           ///< seen samples in the band
  size_t covered = 0;                        ///< of them, within the tolerance of the model
  double fraction() const { return seen == 0 ? 0.0 : double(covered) / double(seen); }
};

/// The share of the seen samples within `tolerance` m of `model` (taken to the
/// reference's frame by reference_T_model), per band between consecutive
/// `band_edges` (m, increasing), then one band for all of them. A model
/// without triangles covers nothing.
std::vector<RangeBand> completenessByRange(
    const std::vector<SurfaceSample>& seen, const common::TriangleMesh& model, float tolerance,
    const std::vector<float>& band_edges,
    const Eigen::Isometry3d& reference_T_model = Eigen::Isometry3d::Identity());

}  // namespace mesh
}  // namespace hull_modelling
