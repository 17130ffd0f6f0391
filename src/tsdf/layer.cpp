#include "hull_modelling/tsdf/layer.h"

#include <cmath>
#include <stdexcept>

namespace hull_modelling {
namespace tsdf {

namespace {

int floorDiv(int a, int b) {
  const int q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

}  // namespace

Block::Block(const Index3& index, int voxels_per_side, float voxel_size)
    : index_(index),
      voxels_per_side_(voxels_per_side),
      voxel_size_(voxel_size),
      origin_(index.cast<float>() * (voxel_size * voxels_per_side)),
      voxels_(std::make_shared<std::vector<TsdfVoxel>>(static_cast<size_t>(voxels_per_side) *
                                                       voxels_per_side * voxels_per_side)) {}

void Block::unshare() { voxels_ = std::make_shared<std::vector<TsdfVoxel>>(*voxels_); }

void Block::shareVoxelsOf(const Block& other) {
  if (other.voxels_per_side_ != voxels_per_side_ || other.voxel_size_ != voxel_size_) {
    throw std::invalid_argument(
        "TSDF block: cannot share the voxels of a block with another voxel size or block size");
  }
  voxels_ = other.voxels_;
}

TsdfLayer::TsdfLayer(float voxel_size, int voxels_per_side)
    : voxel_size_(voxel_size), voxels_per_side_(voxels_per_side) {
  if (!(voxel_size > 0.0f) || voxels_per_side < 2) {
    throw std::invalid_argument(
        "TSDF layer: the voxel size must be positive and a block at least "
        "2 voxels wide");
  }
}

Index3 TsdfLayer::globalIndexOf(const Eigen::Vector3f& p) const {
  return Index3(static_cast<int>(std::floor(p.x() / voxel_size_)),
                static_cast<int>(std::floor(p.y() / voxel_size_)),
                static_cast<int>(std::floor(p.z() / voxel_size_)));
}

Index3 TsdfLayer::blockIndexOfGlobal(const Index3& g) const {
  return Index3(floorDiv(g.x(), voxels_per_side_), floorDiv(g.y(), voxels_per_side_),
                floorDiv(g.z(), voxels_per_side_));
}

Index3 TsdfLayer::localIndexOfGlobal(const Index3& g) const {
  return g - blockIndexOfGlobal(g) * voxels_per_side_;
}

Eigen::Vector3f TsdfLayer::voxelCentre(const Index3& g) const {
  return (g.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * voxel_size_;
}

Block* TsdfLayer::block(const Index3& b) {
  const auto it = blocks_.find(b);
  return it == blocks_.end() ? nullptr : it->second.get();
}

const Block* TsdfLayer::block(const Index3& b) const {
  const auto it = blocks_.find(b);
  return it == blocks_.end() ? nullptr : it->second.get();
}

Block& TsdfLayer::allocateBlock(const Index3& b) {
  std::unique_ptr<Block>& slot = blocks_[b];
  if (!slot) slot = std::make_unique<Block>(b, voxels_per_side_, voxel_size_);
  return *slot;
}

Block& TsdfLayer::shareBlock(const Block& source) {
  if (source.voxelsPerSide() != voxels_per_side_ || source.voxelSize() != voxel_size_) {
    throw std::invalid_argument(
        "TSDF layer: cannot share a block of a layer with another voxel size or block size");
  }
  std::unique_ptr<Block>& slot = blocks_[source.index()];
  if (slot) {
    slot->shareVoxelsOf(source);
  } else {
    slot = std::make_unique<Block>(source);
    slot->clearUpdated();
  }
  return *slot;
}

TsdfLayer TsdfLayer::clone() const {
  TsdfLayer copy(voxel_size_, voxels_per_side_);
  copy.blocks_.reserve(blocks_.size());
  for (const auto& kv : blocks_)
    copy.blocks_.emplace(kv.first, std::make_unique<Block>(*kv.second));
  return copy;
}

TsdfVoxel* TsdfLayer::voxel(const Index3& g, bool allocate) {
  const Index3 b = blockIndexOfGlobal(g);
  Block* blk = allocate ? &allocateBlock(b) : block(b);
  return blk ? &blk->voxel(g - b * voxels_per_side_) : nullptr;
}

const TsdfVoxel* TsdfLayer::voxel(const Index3& g) const {
  const Index3 b = blockIndexOfGlobal(g);
  const Block* blk = block(b);
  return blk ? &blk->voxel(g - b * voxels_per_side_) : nullptr;
}

size_t TsdfLayer::sharedBlockCount() const {
  size_t n = 0;
  for (const auto& kv : blocks_) n += kv.second->sharesVoxels() ? 1 : 0;
  return n;
}

size_t TsdfLayer::memoryBytes() const {
  const size_t per_block =
      sizeof(Block) + sizeof(TsdfVoxel) * voxels_per_side_ * voxels_per_side_ * voxels_per_side_;
  return blocks_.size() * per_block;
}

std::vector<Index3> TsdfLayer::blockIndices() const {
  std::vector<Index3> out;
  out.reserve(blocks_.size());
  for (const auto& kv : blocks_) out.push_back(kv.first);
  return out;
}

std::vector<Index3> TsdfLayer::updatedBlocks(unsigned consumers) const {
  std::vector<Index3> out;
  for (const auto& kv : blocks_) {
    if (kv.second->isUpdated(consumers)) out.push_back(kv.first);
  }
  return out;
}

void TsdfLayer::clearUpdated(unsigned consumers) {
  for (auto& kv : blocks_) kv.second->clearUpdated(consumers);
}

}  // namespace tsdf
}  // namespace hull_modelling
