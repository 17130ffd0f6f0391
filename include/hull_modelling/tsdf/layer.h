#pragma once

// The TSDF layer: voxels grouped in cubic blocks, blocks allocated on demand in a
// hash map, so memory grows with the observed surface, not with a bounding box.
//
// Indices: a voxel's global index g is floor(p / voxel_size) per axis; its block
// is floor(g / voxels_per_side) and its local index g - block * voxels_per_side.
// Voxel g covers [g, g + 1) * voxel_size; its centre is (g + 0.5) * voxel_size.
//
// Copy-on-write: the voxels of a block may be shared with blocks of other layers
// (TsdfLayer::clone, TsdfLayer::shareBlock), so a snapshot of the map for another
// thread costs only the blocks changed while it is in use. Every non-const access
// to the voxels of a shared block copies them first; const access never copies.
// A block may be read in one thread while another thread writes to (and so
// copies) a block it shares its voxels with. Sharing a block (clone, shareBlock,
// copying a Block) must not run at the same time as a write to it; a reference
// from a non-const accessor is valid until the block is shared again.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace hull_modelling {
namespace tsdf {

struct TsdfVoxel {
  float distance = 0.0f;  ///< signed distance to the surface, m (positive in front)
  float weight = 0.0f;    ///< 0: never observed
  float intensity = 0.0f;
  uint8_t r = 0, g = 0, b = 0;
};

using Index3 = Eigen::Vector3i;

struct Index3Hash {
  size_t operator()(const Index3& i) const {
    return static_cast<size_t>(i.x()) * 73856093u ^ static_cast<size_t>(i.y()) * 19349669u ^
           static_cast<size_t>(i.z()) * 83492791u;
  }
};

/// The consumers of block changes. Each has its own flag in every block, so each
/// sees every block changed since it last cleared its flag.
enum UpdateConsumer : uint8_t {
  kMesh = 1u << 0,  ///< MeshIntegrator
  kEsdf = 1u << 1,  ///< EsdfIntegrator
  kAllConsumers = kMesh | kEsdf,
};

/// One change flag per UpdateConsumer (a bit mask).
class UpdateFlags {
 public:
  /// true flags a change for every consumer, false clears every flag.
  UpdateFlags& operator=(bool changed) {
    bits_ = changed ? static_cast<uint8_t>(kAllConsumers) : uint8_t{0};
    return *this;
  }
  /// True when the flag of any of `consumers` (a mask) is set.
  bool test(unsigned consumers = kAllConsumers) const { return (bits_ & consumers) != 0u; }
  void clear(unsigned consumers = kAllConsumers) { bits_ &= static_cast<uint8_t>(~consumers); }
  uint8_t bits() const { return bits_; }

 private:
  uint8_t bits_ = 0u;
};

class Block {
 public:
  Block(const Index3& index, int voxels_per_side, float voxel_size);
  /// A copy shares the voxels until either block changes one (copy-on-write).
  Block(const Block&) = default;
  Block& operator=(const Block&) = default;

  const Index3& index() const { return index_; }
  int voxelsPerSide() const { return voxels_per_side_; }
  float voxelSize() const { return voxel_size_; }
  /// The corner of the block with the smallest coordinates, m.
  Eigen::Vector3f origin() const { return origin_; }

  size_t linear(const Index3& local) const {
    return (static_cast<size_t>(local.z()) * voxels_per_side_ + local.y()) * voxels_per_side_ +
           local.x();
  }
  /// For writing: copies the voxels first when they are shared.
  TsdfVoxel& voxel(const Index3& local) { return voxels()[linear(local)]; }
  const TsdfVoxel& voxel(const Index3& local) const { return (*voxels_)[linear(local)]; }
  /// For writing: copies the voxels first when they are shared.
  std::vector<TsdfVoxel>& voxels() {
    if (voxels_.use_count() != 1) unshare();
    // Pairs with the release of the last other owner, whose reads then come first.
    std::atomic_thread_fence(std::memory_order_acquire);
    return *voxels_;
  }
  const std::vector<TsdfVoxel>& voxels() const { return *voxels_; }

  /// True when the voxels are shared with another block.
  bool sharesVoxels() const { return voxels_.use_count() > 1; }
  /// Takes the voxels of `other` (same geometry), shared until either block
  /// changes one; the flags are not changed.
  void shareVoxelsOf(const Block& other);

  /// Whoever changes a voxel of the block calls markUpdated(); each consumer reads
  /// and clears its own flag.
  void markUpdated() { updated = true; }
  /// True when the flag of any of `consumers` (e.g. kMesh, kMesh | kEsdf) is set.
  bool isUpdated(unsigned consumers = kAllConsumers) const { return updated.test(consumers); }
  void clearUpdated(unsigned consumers = kAllConsumers) { updated.clear(consumers); }

  /// The flags; `updated = true` is markUpdated().
  UpdateFlags updated;

 private:
  void unshare();

  Index3 index_;
  int voxels_per_side_;
  float voxel_size_;
  Eigen::Vector3f origin_;
  std::shared_ptr<std::vector<TsdfVoxel>> voxels_;  ///< never null
};

class TsdfLayer {
 public:
  /// Throws std::invalid_argument unless voxel_size > 0 and voxels_per_side >= 2.
  explicit TsdfLayer(float voxel_size, int voxels_per_side = 16);

  float voxelSize() const { return voxel_size_; }
  int voxelsPerSide() const { return voxels_per_side_; }
  float blockSize() const { return voxel_size_ * voxels_per_side_; }

  Index3 globalIndexOf(const Eigen::Vector3f& p) const;
  Index3 blockIndexOfGlobal(const Index3& global) const;
  Index3 localIndexOfGlobal(const Index3& global) const;
  Eigen::Vector3f voxelCentre(const Index3& global) const;

  Block* block(const Index3& block_index);
  const Block* block(const Index3& block_index) const;
  Block& allocateBlock(const Index3& block_index);
  /// The block at source's index takes the voxels of `source` (a block of a layer
  /// with the same geometry), shared until either changes one; a new block starts
  /// with no flag set, an existing one keeps its flags. Throws
  /// std::invalid_argument when the geometry differs.
  Block& shareBlock(const Block& source);
  /// A copy of the layer that shares every block's voxels (copy-on-write), with
  /// the same flags.
  TsdfLayer clone() const;

  /// The voxel with that global index, or nullptr when its block is not allocated
  /// (unless `allocate`).
  TsdfVoxel* voxel(const Index3& global, bool allocate = false);
  const TsdfVoxel* voxel(const Index3& global) const;

  size_t blockCount() const { return blocks_.size(); }
  /// Blocks whose voxels are shared with another layer (or another block).
  size_t sharedBlockCount() const;
  /// Bytes of the blocks, each counted in full even when its voxels are shared.
  size_t memoryBytes() const;
  std::vector<Index3> blockIndices() const;
  /// Indices of the blocks with the flag of any of `consumers` set.
  std::vector<Index3> updatedBlocks(unsigned consumers = kAllConsumers) const;
  /// Clears the flags of `consumers` in every block.
  void clearUpdated(unsigned consumers = kAllConsumers);
  void clear() { blocks_.clear(); }

 private:
  float voxel_size_;
  int voxels_per_side_;
  std::unordered_map<Index3, std::unique_ptr<Block>, Index3Hash> blocks_;
};

}  // namespace tsdf
}  // namespace hull_modelling
