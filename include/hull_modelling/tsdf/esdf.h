#pragma once

// Euclidean signed distance field (ESDF) from the TSDF, for planners.
//
// The ESDF has the TSDF's voxels and blocks (same voxel size and block size, an
// ESDF block for every TSDF block). A voxel is known (`observed`) when its TSDF
// voxel has a weight > 0 and >= `min_weight`; unknown space stays unknown and
// distances are never propagated through it. The sign is the TSDF's (negative inside / behind
// the surface).
//
// - Band: where |tsdf| <= fixed_band_voxels * voxel size the TSDF value is taken
//   as the exact distance. Every such voxel is a "site".
// - Elsewhere a voxel takes the distance to its closest site of the same sign
//   (parent tracking, as FIESTA, Han et al. 2019): d = |c - c_site| + |d_site|
//   with c the voxel centres, found by a Dijkstra-like wavefront over the 26
//   neighbours through known voxels of the same sign, up to max_distance; known
//   voxels farther from any site hold +-max_distance and no parent.
// - Incremental (raise and lower wavefronts, as Voxblox, Oleynikova et al. 2017):
//   only the TSDF blocks flagged for kEsdf since the last update are re-read.
//   Voxels whose site changed or vanished are reset (raise), then the wavefront
//   restarts from the changed sites and the valid voxels around the reset ones
//   (lower). The result equals a full recomputation up to which of two nearly
//   equally close sites a voxel inherits and which paths of known voxels of one
//   sign exist (in the tests under 0.1 % of the voxels differ, by less than 0.05
//   voxels; on the simulated hull survey with carving, bench_esdf, 0.3 to 0.4 %
//   of the known voxels differ by more than 0.1 voxels, most of them by less
//   than a voxel, and single voxels by up to max_distance, e.g. where the
//   wavefront once reached them through voxels that have since changed sign),
//   besides the lag that site_tolerance_voxels allows.
//
// Accuracy, for a TSDF exact within the band (h the voxel size, D the true
// distance): a propagated |d| is the length of a path to the surface, so it is
// never below D; above D it is off by at most sqrt(3) h in theory. Measured in
// the tests at D >= 2 h: at most 0.25 h over for planes, spheres and the faces of
// a box, 0.6 h around convex edges and corners (the closest sites lie off the
// line to the closest point); at 1 h <= D < 2 h at most 0.5 h on smooth
// surfaces. The band itself carries the TSDF's own error (projective distances
// overestimate at oblique incidence) and, incrementally, up to
// site_tolerance_voxels of lag behind it. Trilinear queries stay within 0.3 h on the
// sphere. Propagation goes only through known voxels: with carving off the TSDF,
// and so the ESDF, is known only within the truncation distance of the surface;
// enable the integrator's `carve_free_space` for an ESDF of the free space.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/tsdf/layer.h"

namespace hull_modelling {
namespace tsdf {

struct EsdfConfig {
  /// Distances are propagated up to this far from the surface; known voxels
  /// farther away hold +-max_distance, m.
  float max_distance = 3.0f;
  /// TSDF voxels with less weight are unknown (the mesher's default).
  float min_weight = 1e-4f;
  /// TSDF values with |distance| <= fixed_band_voxels * voxel size are taken as
  /// exact (the band, whose voxels are the sites). At least sqrt(3)/2 voxels, so
  /// that every surface point has a site within reach of it.
  float fixed_band_voxels = 1.0f;
  /// A band value that moved by at most this (in voxels) since the ESDF took it
  /// is kept, so the voxels that inherit it need no update (re-integration moves
  /// band values by little, often; the default is well below the propagation
  /// error and saves about a third of an update); 0 follows every change.
  float site_tolerance_voxels = 0.1f;
};

struct EsdfVoxel {
  /// Signed distance to the surface, m (negative inside / behind); meaningful
  /// only when observed.
  float distance = 0.0f;
  /// |distance| of the parent site.
  float site_distance = 0.0f;
  /// Offset from this voxel to its parent site, voxels; zero for a site.
  Eigen::Matrix<int16_t, 3, 1> parent = Eigen::Matrix<int16_t, 3, 1>::Zero();
  bool observed = false;    ///< the TSDF voxel has a weight > 0 and >= min_weight
  bool fixed = false;       ///< in the band: distance is the TSDF's
  bool has_parent = false;  ///< false: no site within max_distance (or unknown)
  uint8_t queued = 0;       ///< propagation bookkeeping
};

class EsdfBlock {
 public:
  EsdfBlock(const Index3& index, int voxels_per_side);

  const Index3& index() const { return index_; }
  int voxelsPerSide() const { return voxels_per_side_; }
  size_t linear(const Index3& local) const {
    return (static_cast<size_t>(local.z()) * voxels_per_side_ + local.y()) * voxels_per_side_ +
           local.x();
  }
  EsdfVoxel& voxel(const Index3& local) { return voxels_[linear(local)]; }
  const EsdfVoxel& voxel(const Index3& local) const { return voxels_[linear(local)]; }
  std::vector<EsdfVoxel>& voxels() { return voxels_; }
  const std::vector<EsdfVoxel>& voxels() const { return voxels_; }

  /// The allocated block at index() + offset, offset in {-1, 0, 1}^3, or nullptr
  /// (kept by the layer).
  EsdfBlock* neighbour(int dx, int dy, int dz) const {
    return neighbours_[(dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)];
  }

 private:
  friend class EsdfLayer;
  Index3 index_;
  int voxels_per_side_;
  std::vector<EsdfVoxel> voxels_;
  EsdfBlock* neighbours_[27] = {};
};

/// The ESDF voxels in blocks, with the queries planners need. Indices as in
/// TsdfLayer (voxel g covers [g, g + 1) * voxel_size).
class EsdfLayer {
 public:
  /// Throws std::invalid_argument unless voxel_size > 0 and voxels_per_side >= 2.
  explicit EsdfLayer(float voxel_size, int voxels_per_side = 16);
  /// The geometry of `tsdf` (voxel size and block size).
  explicit EsdfLayer(const TsdfLayer& tsdf);

  float voxelSize() const { return voxel_size_; }
  int voxelsPerSide() const { return voxels_per_side_; }

  Index3 globalIndexOf(const Eigen::Vector3f& p) const;
  Index3 blockIndexOfGlobal(const Index3& global) const;
  Eigen::Vector3f voxelCentre(const Index3& global) const;

  EsdfBlock* block(const Index3& block_index);
  const EsdfBlock* block(const Index3& block_index) const;
  EsdfBlock& allocateBlock(const Index3& block_index);
  void removeBlock(const Index3& block_index);
  const EsdfVoxel* voxel(const Index3& global) const;
  EsdfVoxel* voxel(const Index3& global);

  size_t blockCount() const { return blocks_.size(); }
  /// Block indices in lexicographic order.
  std::vector<Index3> blockIndices() const;
  size_t memoryBytes() const;
  void clear() { blocks_.clear(); }

  /// The signed distance at p, m: trilinear between the 8 voxel centres around p
  /// when all are known, else the value of the voxel containing p. False (and
  /// *distance untouched) when that voxel is unknown.
  bool distanceAt(const Eigen::Vector3f& p, float* distance) const;
  /// The gradient of the trilinear distance at p (about unit length away from
  /// the surface and within max_distance). False when one of the 8 voxels around
  /// p is unknown.
  bool gradientAt(const Eigen::Vector3f& p, Eigen::Vector3f* gradient) const;

  /// The known voxels whose cell along `axis` (0 x, 1 y, 2 z) contains `value`, m:
  /// their centres with the signed distance as intensity, in block then voxel
  /// order. Throws std::invalid_argument for another axis or a non-finite value.
  common::PointCloud slice(int axis, float value) const;

 private:
  float voxel_size_;
  int voxels_per_side_;
  std::unordered_map<Index3, std::unique_ptr<EsdfBlock>, Index3Hash> blocks_;
};

struct EsdfUpdateStats {
  size_t tsdf_blocks = 0;     ///< TSDF blocks read
  size_t changed_voxels = 0;  ///< voxels whose band, sign or knowledge changed
  size_t raised_voxels = 0;   ///< voxels reset because their site changed
  size_t pops = 0;            ///< wavefront steps
};

class EsdfIntegrator {
 public:
  /// Both layers must outlive the integrator; the ESDF layer takes the TSDF's
  /// voxel size and block size. Throws std::invalid_argument for a null layer,
  /// mismatched geometry or a configuration out of range.
  EsdfIntegrator(TsdfLayer* tsdf, EsdfLayer* esdf, const EsdfConfig& config = EsdfConfig());

  /// Updates the ESDF from the TSDF blocks flagged kEsdf (and clears those
  /// flags), or recomputes it from every TSDF block when !only_updated_blocks
  /// or after clear(). ESDF blocks whose TSDF block is gone are removed. The
  /// kEsdf flags belong to one integrator: run one per TSDF layer. Not thread
  /// safe: no integration into the TSDF and no query of the ESDF meanwhile.
  EsdfUpdateStats updateFromTsdf(bool only_updated_blocks = true);
  /// Empties the ESDF; the next update recomputes it from the whole TSDF.
  void clear();

  const EsdfConfig& config() const { return config_; }
  EsdfLayer* layer() const { return esdf_; }

 private:
  TsdfLayer* tsdf_;
  EsdfLayer* esdf_;
  EsdfConfig config_;
  bool full_pending_ = true;
};

}  // namespace tsdf
}  // namespace hull_modelling
