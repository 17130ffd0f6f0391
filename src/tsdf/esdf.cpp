#include "hull_modelling/tsdf/esdf.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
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

// Entries ordered by distance in buckets of a fraction of a voxel, in memory
// order within a bucket: an approximate Dijkstra order. The order decides only
// how often a voxel is visited, not the result (see Propagation).
class BucketQueue {
 public:
  BucketQueue(float max_key, float width)
      : inverse_width_(1.0f / width),
        buckets_(static_cast<size_t>(std::ceil(max_key / width)) + 1) {}

  void push(const VoxelRef& v, float key) {
    const size_t b =
        std::min(static_cast<size_t>(std::max(key, 0.0f) * inverse_width_), buckets_.size() - 1);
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
      // In memory order, which keeps the neighbours read in the cache.
      std::sort(bucket.entries.begin() + static_cast<std::ptrdiff_t>(bucket.head),
                bucket.entries.end(), [](const Entry& a, const Entry& b) -> bool {
                  return a.first.block != b.first.block ? a.first.block < b.first.block
                                                        : a.first.index < b.first.index;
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
  float inverse_width_;
  std::vector<Bucket> buckets_;
  size_t current_ = 0;
  size_t size_ = 0;
};

// The state a voxel can take: its distance and where it comes from.
struct State {
  float distance = 0.0f;
  float site_distance = 0.0f;
  Offset parent = Offset::Zero();
  bool has_parent = false;
};

bool lexicographicLess(const Offset& a, const Offset& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

// The propagation of the sites to the known voxels of their sign.
//
// The field it converges to is unique, whatever the order of the work: a site
// holds its TSDF value; every other known voxel w holds the least candidate,
// ordered by (distance, offset to the site), over its 26 neighbours u of the same
// sign with a site: the distance |c_w - c_s| + |d_s| through u's site s, taken
// only when it is larger than u's own distance (w lies farther from s than u;
// chains of parents run strictly outward, so they cannot loop) and below
// max_distance; none: no parent and +-max_distance. Two states that both satisfy
// this everywhere are equal (compare them from the smallest distance at which
// they differ up), so an incremental update that ends with every voxel
// consistent with its neighbours gives what a full recomputation gives, to the
// bit.
//
// Work: a voxel whose state changes is queued and, when popped, offers its
// candidate to its neighbours (push). A neighbour that held a state taken from
// its former state (same site, same site distance, farther out) takes the new
// one's candidate at once when that is better, else it is marked dirty and, when
// popped, takes the least candidate of its neighbours anew (pull), which may
// raise it. A voxel's flag `shared` says that a neighbour may have taken its
// current state, `pushed` that it has offered it to them.
class Propagation {
 public:
  Propagation(int n, float h, float max_distance, EsdfUpdateStats* stats)
      : n_(n), h_(h), max_distance_(max_distance), stats_(stats), queue_(max_distance, 0.1f * h) {
    const std::vector<Index3>& offsets = neighbourOffsets();
    for (size_t k = 0; k < offsets.size(); ++k) {
      offsets_[k] = offsets[k].cast<int16_t>();
      steps_[k] = (offsets[k].z() * n + offsets[k].y()) * n + offsets[k].x();
    }
    const int64_t reach = static_cast<int64_t>(std::ceil(max_distance / h)) + 2;
    if (3 * reach * reach < (int64_t{1} << 20)) {
      for (int64_t k = 0; k <= 3 * reach * reach; ++k) {
        lengths_.push_back(h * std::sqrt(static_cast<float>(k)));
      }
    }
  }

  // Changes the knowledge, band or sign of `ref`: a site with TSDF value d, a
  // known voxel of d's sign to be evaluated from its neighbours (when
  // `evaluate`; in a full update its neighbours offer it their candidates), or
  // unknown.
  void reset(const VoxelRef& ref, bool observed, bool fixed, float d, bool evaluate) {
    State s;
    if (fixed) {
      s.distance = d;
      s.site_distance = std::abs(d);
      s.has_parent = true;
    } else if (observed) {
      s.distance = d < 0.0f ? -max_distance_ : max_distance_;
    }
    assign(ref, s, d < 0.0f, nullptr);
    EsdfVoxel& v = ref.voxel();
    v.observed = observed;
    v.fixed = fixed;
    drain();
    if (observed && !fixed && evaluate) markDirty(ref, 0.0f);
  }

  void run() {
    VoxelRef ref;
    float key = 0.0f;
    VoxelRef nbs[26];
    while (queue_.pop(&ref, &key)) {
      EsdfVoxel& v = ref.voxel();
      if (v.dirty) {
        v.dirty = false;
        ++stats_->pulls;
        gather(ref, nbs);
        const State s = pull(ref, nbs);
        if (s.has_parent != v.has_parent || s.distance != v.distance ||
            s.site_distance != v.site_distance || s.parent != v.parent) {
          assign(ref, s, negative(v), nbs);
          drain();
          if (v.has_parent && !v.pushed && !v.dirty) push(ref, nbs);
        } else if (v.has_parent && !v.pushed) {
          push(ref, nbs);
        }
        continue;
      }
      if (!v.observed || !v.has_parent || v.pushed || key != std::abs(v.distance)) continue;
      gather(ref, nbs);
      push(ref, nbs);
    }
  }

 private:
  float length(const Offset& o) const {
    const int64_t k = int64_t{o.x()} * o.x() + int64_t{o.y()} * o.y() + int64_t{o.z()} * o.z();
    return k < static_cast<int64_t>(lengths_.size()) ? lengths_[static_cast<size_t>(k)]
                                                     : h_ * std::sqrt(static_cast<float>(k));
  }

  // The 26 neighbours of `ref` in the order of offsets_ (block nullptr where
  // there is no block).
  void gather(const VoxelRef& ref, VoxelRef* out) const {
    const int i = static_cast<int>(ref.index);
    const int n = n_;
    const int x = i % n, y = (i / n) % n, z = i / (n * n);
    if (x > 0 && y > 0 && z > 0 && x < n - 1 && y < n - 1 && z < n - 1) {
      for (int k = 0; k < 26; ++k)
        out[k] = VoxelRef{ref.block, static_cast<uint32_t>(i + steps_[k])};
      return;
    }
    // Per axis and step -1, 0, 1: the block offset and the local coordinate.
    int block_step[3][3], local[3][3];
    const int c[3] = {x, y, z};
    for (int a = 0; a < 3; ++a) {
      for (int d = -1; d <= 1; ++d) {
        const int l = c[a] + d;
        block_step[a][d + 1] = l < 0 ? -1 : (l >= n ? 1 : 0);
        local[a][d + 1] = l - block_step[a][d + 1] * n;
      }
    }
    for (int k = 0; k < 26; ++k) {
      const int dx = offsets_[k].x() + 1, dy = offsets_[k].y() + 1, dz = offsets_[k].z() + 1;
      EsdfBlock* b = ref.block->neighbour(block_step[0][dx], block_step[1][dy], block_step[2][dz]);
      out[k].block = b;
      out[k].index = static_cast<uint32_t>((local[2][dz] * n + local[1][dy]) * n + local[0][dx]);
    }
  }

  // (candidate, offset) comes before the state of w.
  static bool better(float candidate, const Offset& offset, const EsdfVoxel& w) {
    const float dw = std::abs(w.distance);
    return candidate < dw || (candidate == dw && lexicographicLess(offset, w.parent));
  }

  // Writes s into `ref` and queues it; the neighbours that took its former state
  // (nbs: the neighbours, or nullptr) are marked dirty or handed s's candidate
  // when it is better (next_negative: the sign that goes with s).
  void assign(const VoxelRef& ref, const State& s, bool next_negative, const VoxelRef* nbs) {
    EsdfVoxel& v = ref.voxel();
    bool handing = false;
    if (v.shared && v.has_parent) {
      VoxelRef own[26];
      if (nbs == nullptr) {
        gather(ref, own);
        nbs = own;
      }
      handing = release(ref, nbs, s, next_negative);
    }
    // The same site farther away offers every neighbour only more than the
    // former state did, which they had been offered: nothing to push.
    const bool offered = v.pushed && v.has_parent && s.has_parent && s.parent == v.parent &&
                         s.site_distance >= v.site_distance && next_negative == negative(v);
    v.distance = s.distance;
    v.site_distance = s.site_distance;
    v.parent = s.parent;
    v.has_parent = s.has_parent;
    v.shared = handing;
    v.pushed = offered;
    v.dirty = false;
    if (v.has_parent && !offered) queue_.push(ref, std::abs(s.distance));
  }

  // Neighbours handed a better state take it now (and hand theirs on), before
  // anything else changes.
  void drain() {
    while (!handed_.empty()) {
      const auto [nb, next] = handed_.back();
      handed_.pop_back();
      const EsdfVoxel& w = nb.voxel();
      if (w.dirty || (w.has_parent && !better(std::abs(next.distance), next.parent, w))) continue;
      assign(nb, next, negative(w), nullptr);
    }
  }

  void markDirty(const VoxelRef& ref, float key) {
    ref.voxel().dirty = true;
    queue_.push(ref, key);
  }

  // Marks dirty the neighbours whose state is the one `ref` offers them now,
  // or, when its next state `next` (sign next_negative) offers them a better
  // one, hands them that (true when it did).
  bool release(const VoxelRef& ref, const VoxelRef* nbs, const State& next, bool next_negative) {
    const EsdfVoxel& u = ref.voxel();
    const bool neg = negative(u);
    const float du = std::abs(u.distance);
    const bool offers = next.has_parent && next_negative == neg;
    const float next_du = std::abs(next.distance);
    bool handed = false;
    for (int k = 0; k < 26; ++k) {
      if (nbs[k].block == nullptr) continue;
      EsdfVoxel& w = nbs[k].voxel();
      if (!w.observed || w.fixed || !w.has_parent || w.dirty || negative(w) != neg) continue;
      if (w.site_distance != u.site_distance || w.parent != u.parent - offsets_[k]) continue;
      const float dw = std::abs(w.distance);
      if (!(dw > du)) continue;
      if (offers) {
        const Offset offset = next.parent - offsets_[k];
        const float candidate = length(offset) + next.site_distance;
        if (candidate > next_du && candidate < max_distance_ && better(candidate, offset, w)) {
          State s;
          s.distance = neg ? -candidate : candidate;
          s.site_distance = next.site_distance;
          s.parent = offset;
          s.has_parent = true;
          handed_.emplace_back(nbs[k], s);
          handed = true;
          continue;
        }
      }
      ++stats_->raised_voxels;
      markDirty(nbs[k], dw);
    }
    return handed;
  }

  // Offers the state of `ref` to its neighbours nbs.
  void push(const VoxelRef& ref, const VoxelRef* nbs) {
    EsdfVoxel& u = ref.voxel();
    u.shared = true;
    u.pushed = true;
    ++stats_->pops;
    const bool neg = negative(u);
    const float du = std::abs(u.distance);
    for (int k = 0; k < 26; ++k) {
      if (nbs[k].block == nullptr) continue;
      EsdfVoxel& w = nbs[k].voxel();
      if (!w.observed || w.fixed || w.dirty || negative(w) != neg) continue;
      const Offset offset = u.parent - offsets_[k];
      const float candidate = length(offset) + u.site_distance;
      if (!(candidate > du) || candidate >= max_distance_) continue;
      if (w.has_parent && !better(candidate, offset, w)) continue;
      State s;
      s.distance = neg ? -candidate : candidate;
      s.site_distance = u.site_distance;
      s.parent = offset;
      s.has_parent = true;
      assign(nbs[k], s, neg, nullptr);
      drain();
    }
  }

  // The least candidate of the neighbours nbs of `ref` (a known voxel off the
  // band).
  State pull(const VoxelRef& ref, const VoxelRef* nbs) {
    const EsdfVoxel& w = ref.voxel();
    const bool neg = negative(w);
    State best;
    best.distance = neg ? -max_distance_ : max_distance_;
    float best_distance = max_distance_;
    int from = -1;
    for (int k = 0; k < 26; ++k) {
      if (nbs[k].block == nullptr) continue;
      const EsdfVoxel& u = nbs[k].voxel();
      if (!u.observed || !u.has_parent || negative(u) != neg) continue;
      const Offset offset = u.parent + offsets_[k];
      const float candidate = length(offset) + u.site_distance;
      if (!(candidate > std::abs(u.distance)) || candidate >= max_distance_) continue;
      if (best.has_parent &&
          (candidate > best_distance ||
           (candidate == best_distance && !lexicographicLess(offset, best.parent)))) {
        continue;
      }
      best.distance = neg ? -candidate : candidate;
      best.site_distance = u.site_distance;
      best.parent = offset;
      best.has_parent = true;
      best_distance = candidate;
      from = k;
    }
    if (from >= 0) nbs[from].voxel().shared = true;
    return best;
  }

  int n_;
  float h_;
  float max_distance_;
  EsdfUpdateStats* stats_;
  BucketQueue queue_;
  Offset offsets_[26];
  int steps_[26];
  std::vector<float> lengths_;
  std::vector<std::pair<VoxelRef, State>> handed_;
};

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
  if (!(config.full_update_fraction >= 0.0f) || std::isnan(config.full_update_fraction)) {
    throw std::invalid_argument("ESDF integrator: full_update_fraction must be non-negative");
  }
}

void EsdfIntegrator::clear() {
  esdf_->clear();
  full_pending_ = true;
}

EsdfUpdateStats EsdfIntegrator::updateFromTsdf(bool only_updated_blocks) {
  EsdfUpdateStats stats;
  bool full = !only_updated_blocks || full_pending_;
  const float band = config_.fixed_band_voxels * esdf_->voxelSize();
  const float tolerance = config_.site_tolerance_voxels * esdf_->voxelSize();

  std::vector<Index3> changed;
  if (!full) {
    changed = tsdf_->updatedBlocks(kEsdf);
    for (const Index3& b : esdf_->blockIndices()) {
      if (tsdf_->block(b) == nullptr) changed.push_back(b);  // gone from the TSDF
    }
    full = static_cast<double>(changed.size()) >
           static_cast<double>(config_.full_update_fraction) * tsdf_->blockCount();
  }
  if (full) {
    esdf_->clear();
    changed = tsdf_->blockIndices();
  }
  std::sort(changed.begin(), changed.end(), lexicographic);
  stats.tsdf_blocks = changed.size();

  // Blocks first, so that every voxel sees its neighbours.
  std::vector<std::pair<const Block*, EsdfBlock*>> blocks;
  blocks.reserve(changed.size());
  std::vector<Index3> gone;
  for (const Index3& b : changed) {
    const Block* tsdf_block = tsdf_->block(b);
    EsdfBlock* block = tsdf_block != nullptr ? &esdf_->allocateBlock(b) : esdf_->block(b);
    if (block == nullptr) continue;
    if (tsdf_block == nullptr) gone.push_back(b);
    blocks.emplace_back(tsdf_block, block);
  }

  // New band, sign and knowledge of the changed voxels: sites are queued, the
  // other known voxels that changed are evaluated from their neighbours, and the
  // voxels that took their state from a changed one follow.
  Propagation propagation(esdf_->voxelsPerSide(), esdf_->voxelSize(), config_.max_distance, &stats);
  for (const auto& [tsdf_block, block] : blocks) {
    for (uint32_t i = 0; i < block->voxels().size(); ++i) {
      const EsdfVoxel& v = block->voxels()[i];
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
      propagation.reset({block, i}, observed, fixed, d, !full);
    }
  }
  propagation.run();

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
