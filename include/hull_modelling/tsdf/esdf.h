#pragma once

// Euclidean signed distance field (ESDF) from the TSDF, for planners.
//
// The ESDF has the TSDF's voxels and blocks (same voxel size and block size, an
// ESDF block for every TSDF block). A voxel is known (`observed`) when its TSDF
// voxel has a weight > 0 and >= `min_weight`; unknown space stays unknown and
// distances are never propagated through it. The sign is the TSDF's (negative
// inside / behind the surface).
//
// - Band: where |tsdf| <= fixed_band_voxels * voxel size the TSDF value is taken
//   as the exact distance. Every such voxel is a "site".
// - Elsewhere a voxel takes the distance to a close site of the same sign
//   (parent tracking, as FIESTA, Han et al. 2019): d = |c - c_site| + |d_site|
//   with c the voxel centres, handed on over the 26 neighbours through known
//   voxels of the same sign, up to max_distance; known voxels farther from any
//   site hold +-max_distance and no parent. Exactly: each such voxel holds the
//   least, by (distance, offset to the site), of the distances its neighbours
//   offer through their own sites, where a neighbour offers its site only to
//   voxels farther from that site than itself (chains of parents run strictly
//   outward from their site). That field is unique: it does not depend on the
//   order in which the wavefront visits the voxels.
// - Incremental (raise and lower wavefronts, as Voxblox, Oleynikova et al. 2017):
//   only the TSDF blocks flagged for kEsdf since the last update are re-read;
//   sites that changed are queued, voxels that became known or changed sign are
//   evaluated from their neighbours, and every voxel that held a state taken
//   from a voxel that changed is re-evaluated too (which raises it where its
//   site or the path to it went), across block borders. The wavefront runs until
//   every voxel agrees with its neighbours, so the result is that unique field:
//   the full recomputation's, to the bit (tests and bench_esdf compare them
//   voxel by voxel: distance, parent, band and knowledge). With
//   site_tolerance_voxels > 0 (default 0) a band value that moved by less than
//   that keeps its old value, and the result is the full recomputation of the
//   TSDF with those kept band values; it then differs from the recomputation of
//   the TSDF as it is by the lag, which a change of site can carry far (on the
//   simulated hull survey at 0.15 m with 0.1 voxels: 0.1 % of the known voxels by
//   more than 0.1 voxels, single ones by up to half of max_distance).
//   An update that would re-read more than full_update_fraction of the blocks
//   recomputes everything instead, which gives the same field.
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
// sphere. Propagation goes only through known voxels, outward from each site: a
// voxel whose closest site can be reached only around unknown or opposite-sign
// voxels takes a farther site or none. With carving off the TSDF, and so the
// ESDF, is known only within the truncation distance of the surface; enable the
// integrator's `carve_free_space` for an ESDF of the free space.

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
  /// band values by little, often). 0 follows every change: the incremental
  /// ESDF is then the full recomputation's exactly; 0.1 saves about a third of
  /// an incremental update at the price of the lag described above.
  float site_tolerance_voxels = 0.0f;
  /// An incremental update that would re-read more than this fraction of the
  /// TSDF blocks recomputes the whole ESDF instead: the same field (see above),
  /// with less work when most of the map changed. >= 1: always incremental.
  float full_update_fraction = 0.5f;
};

struct EsdfVoxel {
  EsdfVoxel()
      : observed(false),
        fixed(false),
        has_parent(false),
        shared(false),
        pushed(false),
        dirty(false) {}

  /// Signed distance to the surface, m (negative inside / behind); meaningful
  /// only when observed.
  float distance = 0.0f;
  /// |distance| of the parent site.
  float site_distance = 0.0f;
  /// Offset from this voxel to its parent site, voxels; zero for a site.
  Eigen::Matrix<int16_t, 3, 1> parent = Eigen::Matrix<int16_t, 3, 1>::Zero();
  bool observed : 1;    ///< the TSDF voxel has a weight > 0 and >= min_weight
  bool fixed : 1;       ///< in the band: distance is the TSDF's
  bool has_parent : 1;  ///< false: no site within max_distance (or unknown)
  // Propagation bookkeeping.
  bool shared : 1;  ///< a neighbour may hold a state taken from this one
  bool pushed : 1;  ///< the state has been offered to the neighbours
  bool dirty : 1;   ///< to be evaluated again from the neighbours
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
  size_t tsdf_blocks = 0;     ///< TSDF blocks read (all of them in a full update)
  size_t changed_voxels = 0;  ///< voxels whose band, sign or knowledge changed
  /// Voxels re-evaluated because the voxel they took their site from changed.
  size_t raised_voxels = 0;
  size_t pops = 0;   ///< wavefront steps: voxels that offered their distance to the neighbours
  size_t pulls = 0;  ///< voxels that took the least candidate of their neighbours anew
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
