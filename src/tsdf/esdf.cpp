#include "hull_modelling/tsdf/esdf.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <tuple>
#include <unordered_set>
#include <utility>

namespace hull_modelling {
namespace tsdf {

namespace {

using Offset = Eigen::Matrix<int16_t, 3, 1>;

int floorDiv(int a, int b) {
  const int q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

bool lexicographic(const Index3& a, const Index3& b) {
  return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
}

bool negative(const EsdfVoxel& v) { return v.distance < 0.0f; }

// The 26 neighbour offsets.
struct Neighbours {
  Neighbours() {
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx != 0 || dy != 0 || dz != 0) offsets.emplace_back(dx, dy, dz);
        }
      }
    }
  }
  std::vector<Index3> offsets;
};

const std::vector<Index3>& neighbourOffsets() {
  static const Neighbours neighbours;
  return neighbours.offsets;
}

// A voxel by its block and linear index.
struct VoxelRef {
  EsdfBlock* block = nullptr;
  uint32_t index = 0;
  EsdfVoxel& voxel() const { return block->voxels()[index]; }
};

Index3 localOf(uint32_t index, int n) {
  const int i = static_cast<int>(index);
  return Index3(i % n, (i / n) % n, i / (n * n));
}

// The voxel at `local` (each coordinate in [-n, 2n)) relative to `block`, through
// the block's neighbour links; block == nullptr when it is not allocated.
VoxelRef near(EsdfBlock* block, const Index3& local, int n) {
  Index3 l = local;
  int o[3];
  for (int k = 0; k < 3; ++k) {
    o[k] = l[k] < 0 ? -1 : (l[k] >= n ? 1 : 0);
    l[k] -= o[k] * n;
  }
  VoxelRef r;
  r.block = block->neighbour(o[0], o[1], o[2]);
  if (r.block != nullptr) r.index = static_cast<uint32_t>(r.block->linear(l));
  return r;
}

// Entries ordered by distance in buckets (an approximate Dijkstra order; a
// voxel reached again with a smaller distance is simply pushed again). Within a
// bucket the entries go in block and voxel order, which keeps the neighbours
// read in the cache.
class BucketQueue {
 public:
  BucketQueue(float max_key, float width)
      : width_(width), buckets_(static_cast<size_t>(std::ceil(max_key / width)) + 1) {}

  void push(const VoxelRef& v, float key) {
    const size_t b =
        std::min(static_cast<size_t>(std::max(key, 0.0f) / width_), buckets_.size() - 1);
    buckets_[b].entries.push_back({v, key});
    current_ = std::min(current_, b);
    ++size_;
  }
  bool pop(VoxelRef* v, float* key) {
    if (size_ == 0) return false;
    while (buckets_[current_].head == buckets_[current_].entries.size()) {
      buckets_[current_].entries.clear();
      buckets_[current_].head = 0;
      buckets_[current_].sorted = 0;
      ++current_;
    }
    Bucket& bucket = buckets_[current_];
    if (bucket.head == bucket.sorted) {
      std::sort(bucket.entries.begin() + static_cast<std::ptrdiff_t>(bucket.head),
                bucket.entries.end(), [](const Entry& a, const Entry& b) -> bool {
                  const Index3& x = a.first.block->index();
                  const Index3& y = b.first.block->index();
                  return std::make_tuple(x.z(), x.y(), x.x(), a.first.index) <
                         std::make_tuple(y.z(), y.y(), y.x(), b.first.index);
                });
      bucket.sorted = bucket.entries.size();
    }
    *v = bucket.entries[bucket.head].first;
    *key = bucket.entries[bucket.head].second;
    ++bucket.head;
    --size_;
    return true;
  }

 private:
  using Entry = std::pair<VoxelRef, float>;
  struct Bucket {
    std::vector<Entry> entries;
    size_t head = 0;
    size_t sorted = 0;  ///< entries before this are in order
  };
  float width_;
  std::vector<Bucket> buckets_;
  size_t current_ = 0;
  size_t size_ = 0;
};

// The blocks within Chebyshev distance r of `seeds` (separable dilation).
std::unordered_set<Index3, Index3Hash> dilate(const std::vector<Index3>& seeds, int r) {
  std::unordered_set<Index3, Index3Hash> set(seeds.begin(), seeds.end());
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<Index3> current(set.begin(), set.end());
    for (const Index3& b : current) {
      for (int d = -r; d <= r; ++d) {
        if (d != 0) set.insert(b + Index3::Unit(axis) * d);
      }
    }
  }
  return set;
}

}  // namespace

EsdfBlock::EsdfBlock(const Index3& index, int voxels_per_side)
    : index_(index),
      voxels_per_side_(voxels_per_side),
      voxels_(static_cast<size_t>(voxels_per_side) * voxels_per_side * voxels_per_side) {
  neighbours_[13] = this;
}

EsdfLayer::EsdfLayer(float voxel_size, int voxels_per_side)
    : voxel_size_(voxel_size), voxels_per_side_(voxels_per_side) {
  if (!(voxel_size > 0.0f) || !std::isfinite(voxel_size) || voxels_per_side < 2) {
    throw std::invalid_argument(
        "ESDF layer: the voxel size must be positive and a block at least 2 voxels wide");
  }
}

EsdfLayer::EsdfLayer(const TsdfLayer& tsdf) : EsdfLayer(tsdf.voxelSize(), tsdf.voxelsPerSide()) {}

Index3 EsdfLayer::globalIndexOf(const Eigen::Vector3f& p) const {
  return Index3(static_cast<int>(std::floor(p.x() / voxel_size_)),
                static_cast<int>(std::floor(p.y() / voxel_size_)),
                static_cast<int>(std::floor(p.z() / voxel_size_)));
}

Index3 EsdfLayer::blockIndexOfGlobal(const Index3& g) const {
  return Index3(floorDiv(g.x(), voxels_per_side_), floorDiv(g.y(), voxels_per_side_),
                floorDiv(g.z(), voxels_per_side_));
}

Eigen::Vector3f EsdfLayer::voxelCentre(const Index3& g) const {
  return (g.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * voxel_size_;
}

EsdfBlock* EsdfLayer::block(const Index3& b) {
  const auto it = blocks_.find(b);
  return it == blocks_.end() ? nullptr : it->second.get();
}

const EsdfBlock* EsdfLayer::block(const Index3& b) const {
  const auto it = blocks_.find(b);
  return it == blocks_.end() ? nullptr : it->second.get();
}

EsdfBlock& EsdfLayer::allocateBlock(const Index3& b) {
  std::unique_ptr<EsdfBlock>& slot = blocks_[b];
  if (slot) return *slot;
  slot = std::make_unique<EsdfBlock>(b, voxels_per_side_);
  EsdfBlock* self = slot.get();
  for (int i = 0; i < 27; ++i) {
    if (i == 13) continue;
    const Index3 o(i % 3 - 1, (i / 3) % 3 - 1, i / 9 - 1);
    EsdfBlock* other = block(b + o);
    if (other == nullptr) continue;
    self->neighbours_[i] = other;
    other->neighbours_[26 - i] = self;
  }
  return *self;
}

void EsdfLayer::removeBlock(const Index3& b) {
  const auto it = blocks_.find(b);
  if (it == blocks_.end()) return;
  for (int i = 0; i < 27; ++i) {
    EsdfBlock* other = it->second->neighbours_[i];
    if (i != 13 && other != nullptr) other->neighbours_[26 - i] = nullptr;
  }
  blocks_.erase(it);
}

const EsdfVoxel* EsdfLayer::voxel(const Index3& g) const {
  const Index3 b = blockIndexOfGlobal(g);
  const EsdfBlock* blk = block(b);
  return blk ? &blk->voxel(g - b * voxels_per_side_) : nullptr;
}

EsdfVoxel* EsdfLayer::voxel(const Index3& g) {
  const Index3 b = blockIndexOfGlobal(g);
  EsdfBlock* blk = block(b);
  return blk ? &blk->voxel(g - b * voxels_per_side_) : nullptr;
}

std::vector<Index3> EsdfLayer::blockIndices() const {
  std::vector<Index3> out;
  out.reserve(blocks_.size());
  for (const auto& kv : blocks_) out.push_back(kv.first);
  std::sort(out.begin(), out.end(), lexicographic);
  return out;
}

size_t EsdfLayer::memoryBytes() const {
  const size_t n = static_cast<size_t>(voxels_per_side_);
  return blocks_.size() * (sizeof(EsdfBlock) + sizeof(EsdfVoxel) * n * n * n);
}

bool EsdfLayer::distanceAt(const Eigen::Vector3f& p, float* distance) const {
  if (!p.allFinite()) return false;
  const Eigen::Vector3f q = p / voxel_size_ - Eigen::Vector3f::Constant(0.5f);
  const Index3 g0(static_cast<int>(std::floor(q.x())), static_cast<int>(std::floor(q.y())),
                  static_cast<int>(std::floor(q.z())));
  const Eigen::Vector3f f = q - g0.cast<float>();
  float sum = 0.0f;
  bool all = true;
  for (int i = 0; i < 8 && all; ++i) {
    const Index3 c(i & 1, (i >> 1) & 1, (i >> 2) & 1);
    const EsdfVoxel* v = voxel(g0 + c);
    if (v == nullptr || !v->observed) {
      all = false;
      break;
    }
    const float w = (c.x() ? f.x() : 1.0f - f.x()) * (c.y() ? f.y() : 1.0f - f.y()) *
                    (c.z() ? f.z() : 1.0f - f.z());
    sum += w * v->distance;
  }
  if (all) {
    *distance = sum;
    return true;
  }
  const EsdfVoxel* v = voxel(globalIndexOf(p));
  if (v == nullptr || !v->observed) return false;
  *distance = v->distance;
  return true;
}

bool EsdfLayer::gradientAt(const Eigen::Vector3f& p, Eigen::Vector3f* gradient) const {
  if (!p.allFinite()) return false;
  const Eigen::Vector3f q = p / voxel_size_ - Eigen::Vector3f::Constant(0.5f);
  const Index3 g0(static_cast<int>(std::floor(q.x())), static_cast<int>(std::floor(q.y())),
                  static_cast<int>(std::floor(q.z())));
  const Eigen::Vector3f f = q - g0.cast<float>();
  float d[8];
  for (int i = 0; i < 8; ++i) {
    const EsdfVoxel* v = voxel(g0 + Index3(i & 1, (i >> 1) & 1, (i >> 2) & 1));
    if (v == nullptr || !v->observed) return false;
    d[i] = v->distance;
  }
  // d[x + 2y + 4z]; each component averages the differences along its axis.
  Eigen::Vector3f g = Eigen::Vector3f::Zero();
  for (int axis = 0; axis < 3; ++axis) {
    const int step = 1 << axis;
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    for (int i = 0; i < 8; ++i) {
      if (i & step) continue;
      const float wa = (i >> a) & 1 ? f[a] : 1.0f - f[a];
      const float wb = (i >> b) & 1 ? f[b] : 1.0f - f[b];
      g[axis] += wa * wb * (d[i + step] - d[i]);
    }
  }
  *gradient = g / voxel_size_;
  return true;
}

common::PointCloud EsdfLayer::slice(int axis, float value) const {
  if (axis < 0 || axis > 2) {
    throw std::invalid_argument("ESDF slice: the axis must be 0 (x), 1 (y) or 2 (z), not " +
                                std::to_string(axis));
  }
  if (!std::isfinite(value)) throw std::invalid_argument("ESDF slice: the position is not finite");
  const int n = voxels_per_side_;
  const int g = static_cast<int>(std::floor(value / voxel_size_));
  const int b = floorDiv(g, n);
  const int l = g - b * n;
  common::PointCloud cloud;
  for (const Index3& index : blockIndices()) {
    if (index[axis] != b) continue;
    const EsdfBlock* blk = block(index);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        Index3 local;
        local[axis] = l;
        local[(axis + 1) % 3] = i;
        local[(axis + 2) % 3] = j;
        const EsdfVoxel& v = blk->voxel(local);
        if (!v.observed) continue;
        cloud.points.push_back(voxelCentre(index * n + local));
        cloud.intensity.push_back(v.distance);
      }
    }
  }
  cloud.width = static_cast<uint32_t>(cloud.points.size());
  cloud.height = 1;
  return cloud;
}

EsdfIntegrator::EsdfIntegrator(TsdfLayer* tsdf, EsdfLayer* esdf, const EsdfConfig& config)
    : tsdf_(tsdf), esdf_(esdf), config_(config) {
  if (tsdf == nullptr || esdf == nullptr) {
    throw std::invalid_argument("ESDF integrator: no TSDF or ESDF layer");
  }
  if (tsdf->voxelSize() != esdf->voxelSize() || tsdf->voxelsPerSide() != esdf->voxelsPerSide()) {
    throw std::invalid_argument(
        "ESDF integrator: the ESDF layer's voxel size and block size differ from the TSDF's");
  }
  if (!(config.max_distance > 0.0f) || !std::isfinite(config.max_distance) ||
      config.max_distance / tsdf->voxelSize() > 30000.0f) {
    throw std::invalid_argument(
        "ESDF integrator: max_distance must be positive and below 30000 voxels");
  }
  if (!(config.min_weight >= 0.0f) || !std::isfinite(config.min_weight)) {
    throw std::invalid_argument("ESDF integrator: min_weight must be finite and non-negative");
  }
  if (!(config.fixed_band_voxels > 0.0f) || !std::isfinite(config.fixed_band_voxels)) {
    throw std::invalid_argument("ESDF integrator: fixed_band_voxels must be positive");
  }
  if (!(config.site_tolerance_voxels >= 0.0f) || !std::isfinite(config.site_tolerance_voxels)) {
    throw std::invalid_argument(
        "ESDF integrator: site_tolerance_voxels must be finite and non-negative");
  }
}

void EsdfIntegrator::clear() {
  esdf_->clear();
  full_pending_ = true;
}

EsdfUpdateStats EsdfIntegrator::updateFromTsdf(bool only_updated_blocks) {
  EsdfUpdateStats stats;
  const bool full = !only_updated_blocks || full_pending_;
  const int n = esdf_->voxelsPerSide();
  const float h = esdf_->voxelSize();
  const float band = config_.fixed_band_voxels * h;
  const float tolerance = config_.site_tolerance_voxels * h;
  const float max_distance = config_.max_distance;
  const std::vector<Index3>& neighbours = neighbourOffsets();

  std::vector<Index3> changed;
  if (full) {
    esdf_->clear();
    changed = tsdf_->blockIndices();
  } else {
    changed = tsdf_->updatedBlocks(kEsdf);
    for (const Index3& b : esdf_->blockIndices()) {
      if (tsdf_->block(b) == nullptr) changed.push_back(b);  // gone from the TSDF
    }
  }
  std::sort(changed.begin(), changed.end(), lexicographic);
  stats.tsdf_blocks = changed.size();

  BucketQueue queue(max_distance, 0.5f * h);
  std::vector<VoxelRef> reset;  // known voxels that lost their distance
  std::vector<Index3> site_blocks, gone;

  // New band, sign and knowledge of the changed voxels. Sites are queued; the
  // other known voxels that changed start again from max_distance.
  for (const Index3& b : changed) {
    const Block* tsdf_block = tsdf_->block(b);
    EsdfBlock* block = tsdf_block != nullptr ? &esdf_->allocateBlock(b) : esdf_->block(b);
    if (block == nullptr) continue;
    if (tsdf_block == nullptr) gone.push_back(b);
    bool site_changed = false;
    for (uint32_t i = 0; i < block->voxels().size(); ++i) {
      EsdfVoxel& v = block->voxels()[i];
      bool observed = false, fixed = false;
      float d = 0.0f;
      if (tsdf_block != nullptr) {
        const TsdfVoxel& t = tsdf_block->voxels()[i];
        observed = t.weight >= config_.min_weight && t.weight > 0.0f;
        d = t.distance;
        fixed = observed && std::abs(d) <= band;
      }
      if (observed == v.observed && fixed == v.fixed) {
        if (!observed) continue;
        if ((d < 0.0f) == negative(v) && (!fixed || std::abs(d - v.distance) <= tolerance)) {
          continue;
        }
      }
      ++stats.changed_voxels;
      site_changed = site_changed || v.fixed;
      v.observed = observed;
      v.fixed = fixed;
      v.parent.setZero();
      if (fixed) {
        v.distance = d;
        v.site_distance = std::abs(d);
        v.has_parent = true;
        queue.push({block, i}, v.site_distance);
      } else {
        v.distance = observed ? (d < 0.0f ? -max_distance : max_distance) : 0.0f;
        v.has_parent = false;
        if (observed) reset.push_back({block, i});
      }
    }
    if (site_changed) site_blocks.push_back(b);
  }

  // Raise: every voxel whose parent site changed or vanished is reset. A parent
  // lies within max_distance, so within r blocks of its child.
  if (!full && !site_blocks.empty()) {
    const int r = static_cast<int>(std::ceil(max_distance / (h * n)));
    const std::unordered_set<Index3, Index3Hash> near_set = dilate(site_blocks, r);
    std::vector<Index3> region;
    for (const Index3& b : near_set) {
      if (esdf_->block(b) != nullptr) region.push_back(b);
    }
    std::sort(region.begin(), region.end(), lexicographic);
    for (const Index3& b : region) {
      EsdfBlock* block = esdf_->block(b);
      for (uint32_t i = 0; i < block->voxels().size(); ++i) {
        EsdfVoxel& v = block->voxels()[i];
        if (!v.observed || v.fixed || !v.has_parent) continue;
        const Index3 p = localOf(i, n) + v.parent.cast<int>();
        const EsdfVoxel* site = nullptr;
        if ((p.array() >= -n).all() && (p.array() < 2 * n).all()) {
          const VoxelRef ref = near(block, p, n);
          if (ref.block != nullptr) site = &ref.voxel();
        } else {
          site = esdf_->voxel(b * n + p);
        }
        if (site != nullptr && site->observed && site->fixed && negative(*site) == negative(v) &&
            std::abs(site->distance) == v.site_distance) {
          continue;
        }
        v.distance = negative(v) ? -max_distance : max_distance;
        v.has_parent = false;
        v.parent.setZero();
        reset.push_back({block, i});
        ++stats.raised_voxels;
      }
    }
  }

  // The valid voxels around the reset ones carry their sites into them. (In a
  // full update every valid voxel is a site, already queued.)
  if (!full) {
    for (const VoxelRef& ref : reset) {
      const Index3 local = localOf(ref.index, n);
      const bool neg = negative(ref.voxel());
      for (const Index3& o : neighbours) {
        const VoxelRef nb = near(ref.block, local + o, n);
        if (nb.block == nullptr) continue;
        EsdfVoxel& w = nb.voxel();
        if (!w.observed || !w.has_parent || w.queued || negative(w) != neg) continue;
        w.queued = 1;
        queue.push(nb, std::abs(w.distance));
      }
    }
  }

  // Lower: the wavefront from the queued voxels; each neighbour of the same sign
  // takes the popped voxel's site when that is closer than its own.
  // Linear index steps to the neighbours inside a block, and h * sqrt(k) for the
  // squared offsets k up to max_distance (and a voxel beyond).
  std::vector<int> steps;
  for (const Index3& o : neighbours) steps.push_back((o.z() * n + o.y()) * n + o.x());
  const int64_t reach = static_cast<int64_t>(std::ceil(max_distance / h)) + 2;
  std::vector<float> lengths;
  if (3 * reach * reach < (int64_t{1} << 20)) {
    for (int64_t k = 0; k <= 3 * reach * reach; ++k) {
      lengths.push_back(h * std::sqrt(static_cast<float>(k)));
    }
  }
  const auto length = [&](const Offset& o) -> float {
    const int64_t k = int64_t{o.x()} * o.x() + int64_t{o.y()} * o.y() + int64_t{o.z()} * o.z();
    return k < static_cast<int64_t>(lengths.size()) ? lengths[static_cast<size_t>(k)]
                                                    : h * std::sqrt(static_cast<float>(k));
  };

  VoxelRef ref;
  float key = 0.0f;
  while (queue.pop(&ref, &key)) {
    EsdfVoxel& u = ref.voxel();
    u.queued = 0;
    if (!u.observed || !u.has_parent || std::abs(u.distance) < key) continue;  // stale
    ++stats.pops;
    const bool neg = negative(u);
    const Index3 local = localOf(ref.index, n);
    const bool inside = (local.array() > 0).all() && (local.array() < n - 1).all();
    for (size_t k = 0; k < neighbours.size(); ++k) {
      const Index3& o = neighbours[k];
      const VoxelRef nb =
          inside
              ? VoxelRef{ref.block, static_cast<uint32_t>(static_cast<int>(ref.index) + steps[k])}
              : near(ref.block, local + o, n);
      if (nb.block == nullptr) continue;
      EsdfVoxel& w = nb.voxel();
      if (!w.observed || w.fixed || negative(w) != neg) continue;
      const Offset offset = u.parent - o.cast<int16_t>();
      const float candidate = length(offset) + u.site_distance;
      if (candidate >= max_distance || candidate >= std::abs(w.distance)) continue;
      w.distance = neg ? -candidate : candidate;
      w.site_distance = u.site_distance;
      w.parent = offset;
      w.has_parent = true;
      queue.push(nb, candidate);
    }
  }

  for (const Index3& b : gone) esdf_->removeBlock(b);
  if (full) {
    tsdf_->clearUpdated(kEsdf);
  } else {
    for (const Index3& b : changed) {
      Block* block = tsdf_->block(b);
      if (block != nullptr) block->clearUpdated(kEsdf);
    }
  }
  full_pending_ = false;
  return stats;
}

}  // namespace tsdf
}  // namespace hull_modelling
