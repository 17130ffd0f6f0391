#include "hull_modelling/tsdf/mesher.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <tuple>
#include <unordered_set>

namespace hull_modelling {
namespace tsdf {

namespace {

// Cube corner c sits at offset (c & 1, (c >> 1) & 1, (c >> 2) & 1) from the lowest
// corner. A cube edge runs along `axis` from corner `lower` to `upper`.
struct CubeEdge {
  int lower = 0, upper = 0, axis = 0;
};

// The triangles of every case (bit c set: corner c is inside, distance < 0), as
// edge triples, derived from the cube's faces instead of typed in:
// - on each face, walked counter-clockwise seen from outside the cube, a segment
//   starts where the walk enters the inside and ends where it next leaves it, so
//   an ambiguous face always keeps its two inside corners apart; a shared face gives
//   the same segments, reversed, to both cubes, so the surface has no cracks;
// - every crossed edge starts one segment and ends another, so the segments chain
//   into closed loops, fanned into triangles. A loop wound this way turns
//   counter-clockwise around the normal pointing away from the inside.
struct CaseTables {
  std::array<CubeEdge, 12> edges;
  std::array<std::vector<std::array<int8_t, 3>>, 256> triangles;

  CaseTables() {
    int e = 0;
    for (int axis = 0; axis < 3; ++axis) {
      for (int c = 0; c < 8; ++c) {
        if (c & (1 << axis)) continue;
        edges[e++] = CubeEdge{c, c | (1 << axis), axis};
      }
    }
    const auto edge_between = [this](int a, int b) -> int {
      for (int i = 0; i < 12; ++i) {
        if ((edges[i].lower == a && edges[i].upper == b) ||
            (edges[i].lower == b && edges[i].upper == a)) {
          return i;
        }
      }
      throw std::logic_error("marching cubes: corners are not adjacent");
    };
    // Edges on a common face: both off the face's axis k, on the same side of it.
    const auto share_face = [this](int a, int b) -> bool {
      for (int k = 0; k < 3; ++k) {
        const CubeEdge &ea = edges[a], &eb = edges[b];
        if (ea.axis != k && eb.axis != k && ((ea.lower >> k) & 1) == ((eb.lower >> k) & 1)) {
          return true;
        }
      }
      return false;
    };
    std::vector<std::array<int, 4>> faces;
    for (int k = 0; k < 3; ++k) {
      const int u = 1 << ((k + 1) % 3), v = 1 << ((k + 2) % 3);
      for (int side = 0; side < 2; ++side) {
        const int base = side << k;
        // (u, v, k) is right-handed: this order is counter-clockwise seen from +k.
        std::array<int, 4> quad{base, base | u, base | u | v, base | v};
        if (side == 0) std::swap(quad[1], quad[3]);
        faces.push_back(quad);
      }
    }
    for (int config = 0; config < 256; ++config) {
      const auto inside = [config](int c) -> bool { return (config >> c) & 1; };
      std::array<int, 12> next;
      next.fill(-1);
      for (const auto& f : faces) {
        for (int i = 0; i < 4; ++i) {
          if (inside(f[i]) || !inside(f[(i + 1) % 4])) continue;
          int j = (i + 1) % 4;
          while (!(inside(f[j]) && !inside(f[(j + 1) % 4]))) j = (j + 1) % 4;
          next[edge_between(f[i], f[(i + 1) % 4])] = edge_between(f[j], f[(j + 1) % 4]);
        }
      }
      std::array<bool, 12> used{};
      for (int start = 0; start < 12; ++start) {
        if (next[start] < 0 || used[start]) continue;
        std::vector<int> loop;
        for (int cur = start; !used[cur]; cur = next[cur]) {
          used[cur] = true;
          loop.push_back(cur);
        }
        // Fan from a vertex none of whose diagonals lies on a cube face: such a
        // diagonal could also be drawn by the neighbouring cube, and an edge used
        // by four triangles.
        const int n = static_cast<int>(loop.size());
        const auto fans_from = [&](int a) -> bool {
          for (int d = 2; d + 1 < n; ++d) {
            if (share_face(loop[a], loop[(a + d) % n])) return false;
          }
          return true;
        };
        int apex = 0;
        while (apex < n && !fans_from(apex)) ++apex;
        if (apex == n) throw std::logic_error("marching cubes: no fan for a loop");
        for (int i = 1; i + 1 < n; ++i) {
          triangles[config].push_back({static_cast<int8_t>(loop[apex]),
                                       static_cast<int8_t>(loop[(apex + i) % n]),
                                       static_cast<int8_t>(loop[(apex + i + 1) % n])});
        }
      }
    }
  }
};

const CaseTables& tables() {
  static const CaseTables t;
  return t;
}

uint8_t toByte(float x) { return static_cast<uint8_t>(std::lround(std::clamp(x, 0.0f, 255.0f))); }

constexpr float kUnobserved = std::numeric_limits<float>::quiet_NaN();

// The derivative at a voxel from its neighbours on one axis (NaN: unobserved):
// central, or one-sided next to an unobserved voxel.
float derivative(float minus, float centre, float plus, float voxel_size) {
  const bool has_minus = !std::isnan(minus), has_plus = !std::isnan(plus);
  if (has_minus && has_plus) return (plus - minus) / (2.0f * voxel_size);
  if (has_plus) return (plus - centre) / voxel_size;
  if (has_minus) return (centre - minus) / voxel_size;
  return 0.0f;
}

// The normal at fraction s of the edge along `axis` between voxels of distances
// da and db and gradients ga and gb.
Eigen::Vector3f edgeNormal(const Eigen::Vector3f& ga, const Eigen::Vector3f& gb, float s, int axis,
                           float da, float db) {
  Eigen::Vector3f normal = (1.0f - s) * ga + s * gb;
  const float len = normal.norm();
  if (len > 0.0f && std::isfinite(len)) return normal / len;
  return Eigen::Vector3f::Unit(axis) * (db > da ? 1.0f : -1.0f);
}

float layerDistance(const TsdfLayer& layer, const Index3& g, float min_weight) {
  const TsdfVoxel* v = layer.voxel(g);
  return v != nullptr && v->weight >= min_weight ? v->distance : kUnobserved;
}

Eigen::Vector3f layerGradient(const TsdfLayer& layer, const Index3& g, float min_weight) {
  const float centre = layerDistance(layer, g, min_weight);
  Eigen::Vector3f grad;
  for (int a = 0; a < 3; ++a) {
    const Index3 e = Index3::Unit(a);
    grad[a] = derivative(layerDistance(layer, g - e, min_weight), centre,
                         layerDistance(layer, g + e, min_weight), layer.voxelSize());
  }
  return grad;
}

// Recomputes the normals of the vertices whose gradients read voxels below the
// block (an edge starting on one of its lower faces), as the meshing would.
void refreshLowerNormals(const TsdfLayer& layer, float min_weight, BlockMesh* m) {
  for (size_t i = 0; i < m->vertices.size(); ++i) {
    const EdgeKey& e = m->edges[i];
    if ((layer.localIndexOfGlobal(e.voxel).array() != 0).all()) continue;
    const Index3 g1 = e.voxel + Index3::Unit(e.axis);
    const float da = layerDistance(layer, e.voxel, min_weight);
    const float db = layerDistance(layer, g1, min_weight);
    m->normals[i] =
        edgeNormal(layerGradient(layer, e.voxel, min_weight), layerGradient(layer, g1, min_weight),
                   da / (da - db), e.axis, da, db);
  }
}

// The voxels a block's cubes and gradients read: global indices from the block's
// first voxel - 1 to its last + 2 per axis, copied out of up to 27 blocks.
struct Neighbourhood {
  int n = 0;     // voxels per side of a block
  int side = 0;  // n + 3
  std::array<int, 3> stride{};
  std::vector<float> distance;            // NaN where unobserved
  std::vector<int32_t> edge_vertex;       // vertex of each lattice edge of the block, or -1
  std::array<const Block*, 27> blocks{};  // (x + 1) + 3 (y + 1) + 9 (z + 1) for offsets -1..1

  void resize(int voxels_per_side) {
    if (n == voxels_per_side) return;
    n = voxels_per_side;
    side = n + 3;
    stride = {1, side, side * side};
    const size_t count = static_cast<size_t>(side) * side * side;
    distance.assign(count, kUnobserved);
    edge_vertex.assign(static_cast<size_t>(n + 1) * (n + 1) * (n + 1) * 3, -1);
  }

  // Copies the voxels; false when the block has no observed voxel (hence no cube).
  bool fill(const TsdfLayer& layer, const Index3& block_index, float min_weight) {
    resize(layer.voxelsPerSide());
    for (int i = 0; i < 27; ++i) {
      blocks[i] = layer.block(block_index + Index3(i % 3 - 1, (i / 3) % 3 - 1, i / 9 - 1));
    }
    // Per neighbour offset -1, 0, 1: the first padded index, the first local one, the count.
    const int first[3] = {0, 1, n + 1}, local[3] = {n - 1, 0, 0}, count[3] = {1, n, 2};
    const auto copy = [&](int i) -> bool {
      const int ox = i % 3, oy = (i / 3) % 3, oz = i / 9;
      const Block* b = blocks[i];
      bool any = false;
      for (int z = 0; z < count[oz]; ++z) {
        for (int y = 0; y < count[oy]; ++y) {
          size_t p = index(first[ox], first[oy] + y, first[oz] + z);
          if (b == nullptr) {
            std::fill_n(distance.begin() + p, count[ox], kUnobserved);
            continue;
          }
          const TsdfVoxel* v =
              &b->voxels()[(static_cast<size_t>(local[oz] + z) * n + local[oy] + y) * n +
                           local[ox]];
          for (int x = 0; x < count[ox]; ++x, ++p, ++v) {
            const bool seen = v->weight >= min_weight;
            distance[p] = seen ? v->distance : kUnobserved;
            any |= seen;
          }
        }
      }
      return any;
    };
    if (!copy(13)) return false;
    for (int i = 0; i < 27; ++i) {
      if (i != 13) copy(i);
    }
    return true;
  }

  bool observed(size_t p) const { return !std::isnan(distance[p]); }

  // The voxel at padded index p, which must be observed.
  const TsdfVoxel& voxel(size_t p) const {
    const int c[3] = {static_cast<int>(p % side), static_cast<int>((p / side) % side),
                      static_cast<int>(p / (static_cast<size_t>(side) * side))};
    int i = 0, l[3];
    for (int a = 2; a >= 0; --a) {
      const int o = c[a] == 0 ? 0 : (c[a] <= n ? 1 : 2);
      i = i * 3 + o;
      l[a] = o == 0 ? n - 1 : (o == 1 ? c[a] - 1 : c[a] - 1 - n);
    }
    return blocks[i]->voxels()[(static_cast<size_t>(l[2]) * n + l[1]) * n + l[0]];
  }

  size_t index(int x, int y, int z) const { return (static_cast<size_t>(z) * side + y) * side + x; }

  Eigen::Vector3f gradient(size_t p, float voxel_size) const {
    Eigen::Vector3f g;
    for (int a = 0; a < 3; ++a) {
      g[a] = derivative(distance[p - stride[a]], distance[p], distance[p + stride[a]], voxel_size);
    }
    return g;
  }
};

}  // namespace

void BlockMesh::clear() {
  vertices.clear();
  normals.clear();
  colours.clear();
  edges.clear();
  triangles.clear();
  z_min = z_max = 0.0f;
}

common::Rgb heightColour(float z, float z_min, float z_max) {
  float t = z_max > z_min ? (z - z_min) / (z_max - z_min) : 0.5f;
  t = std::clamp(std::isfinite(t) ? t : 0.5f, 0.0f, 1.0f) * 4.0f;
  // Blue -> cyan -> green -> yellow -> red, linear in each quarter.
  float r = 0, g = 0, b = 0;
  if (t < 1.0f) {
    g = t, b = 1.0f;
  } else if (t < 2.0f) {
    g = 1.0f, b = 2.0f - t;
  } else if (t < 3.0f) {
    r = t - 2.0f, g = 1.0f;
  } else {
    r = 1.0f, g = 4.0f - t;
  }
  return common::Rgb{toByte(r * 255.0f), toByte(g * 255.0f), toByte(b * 255.0f)};
}

namespace {

// Whether the surface crosses an edge of the cube between distances that differ
// by more than max_jump (MesherConfig::max_crossing_jump_voxels).
bool hasDiscontinuity(const float* d, const std::array<size_t, 8>& corner, int config_bits,
                      float max_jump) {
  for (const CubeEdge& e : tables().edges) {
    if (((config_bits >> e.lower) & 1) == ((config_bits >> e.upper) & 1)) continue;
    if (std::abs(d[corner[e.lower]] - d[corner[e.upper]]) > max_jump) return true;
  }
  return false;
}

void meshBlockWith(const TsdfLayer& layer, const Index3& block_index, const MesherConfig& config,
                   float z_min, float z_max, Neighbourhood* nb, BlockMesh* out) {
  out->clear();
  if (layer.block(block_index) == nullptr) return;
  if (!nb->fill(layer, block_index, config.min_weight)) return;
  const CaseTables& t = tables();
  const int n = nb->n;
  const float h = layer.voxelSize();
  const Index3 base = block_index * n;
  std::array<size_t, 8> corner;
  for (int c = 0; c < 8; ++c) {
    corner[c] =
        (c & 1) * nb->stride[0] + ((c >> 1) & 1) * nb->stride[1] + ((c >> 2) & 1) * nb->stride[2];
  }
  const int en = n + 1;
  std::vector<size_t> touched;
  const float max_jump = config.max_crossing_jump_voxels > 0.0f
                             ? config.max_crossing_jump_voxels * h
                             : std::numeric_limits<float>::infinity();

  // The vertex on the edge from padded voxel p along `axis`; local cube index l.
  const auto vertex_on = [&](size_t p, const Index3& l, int axis) -> int32_t {
    const size_t slot = ((static_cast<size_t>(l.z()) * en + l.y()) * en + l.x()) * 3 + axis;
    int32_t& id = nb->edge_vertex[slot];
    if (id >= 0) return id;
    id = static_cast<int32_t>(out->vertices.size());
    touched.push_back(slot);
    const size_t q = p + nb->stride[axis];
    const float da = nb->distance[p], db = nb->distance[q];
    const float s = da / (da - db);
    const Index3 g = base + l;
    Eigen::Vector3f pos = layer.voxelCentre(g);
    pos[axis] += s * h;
    out->vertices.push_back(pos);
    out->edges.push_back(EdgeKey{g, axis});
    out->normals.push_back(edgeNormal(nb->gradient(p, h), nb->gradient(q, h), s, axis, da, db));
    const TsdfVoxel& va = nb->voxel(p);
    const TsdfVoxel& vb = nb->voxel(q);
    switch (config.colour_mode) {
      case MeshColourMode::kFused:
        out->colours.push_back(common::Rgb{toByte((1.0f - s) * va.r + s * vb.r),
                                           toByte((1.0f - s) * va.g + s * vb.g),
                                           toByte((1.0f - s) * va.b + s * vb.b)});
        break;
      case MeshColourMode::kIntensity: {
        const float i = (1.0f - s) * va.intensity + s * vb.intensity;
        const float span = config.intensity_max - config.intensity_min;
        const float grey = span > 0.0f ? (i - config.intensity_min) / span : 0.5f;
        const uint8_t v = toByte(grey * 255.0f);
        out->colours.push_back(common::Rgb{v, v, v});
        break;
      }
      case MeshColourMode::kHeight:
        out->colours.push_back(heightColour(pos.z(), z_min, z_max));
        break;
      case MeshColourMode::kNone:
        break;
    }
    return id;
  };

  for (int z = 0; z < n; ++z) {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const size_t p = nb->index(x + 1, y + 1, z + 1);
        const float* d = nb->distance.data() + p;
        // NaN, an unobserved corner, spreads to the sum.
        const float sum = ((d[corner[0]] + d[corner[1]]) + (d[corner[2]] + d[corner[3]])) +
                          ((d[corner[4]] + d[corner[5]]) + (d[corner[6]] + d[corner[7]]));
        if (std::isnan(sum)) continue;
        int config_bits = 0;
        for (int c = 0; c < 8; ++c) config_bits |= (d[corner[c]] < 0.0f) << c;
        if (config_bits == 0 || config_bits == 255) continue;
        if (max_jump < std::numeric_limits<float>::infinity() &&
            hasDiscontinuity(d, corner, config_bits, max_jump)) {
          continue;
        }
        std::array<int32_t, 12> ids;
        ids.fill(-1);
        for (const auto& tri : t.triangles[config_bits]) {
          Eigen::Vector3i v;
          for (int k = 0; k < 3; ++k) {
            const CubeEdge& e = t.edges[tri[k]];
            if (ids[tri[k]] < 0) {
              const Index3 l(x + (e.lower & 1), y + ((e.lower >> 1) & 1), z + ((e.lower >> 2) & 1));
              ids[tri[k]] = vertex_on(p + corner[e.lower], l, e.axis);
            }
            v[k] = ids[tri[k]];
          }
          out->triangles.push_back(v);
        }
      }
    }
  }
  for (size_t slot : touched) nb->edge_vertex[slot] = -1;
  if (!out->vertices.empty()) {
    out->z_min = out->z_max = out->vertices.front().z();
    for (const auto& v : out->vertices) {
      out->z_min = std::min(out->z_min, v.z());
      out->z_max = std::max(out->z_max, v.z());
    }
  }
}

}  // namespace

void meshBlock(const TsdfLayer& layer, const Index3& block_index, const MesherConfig& config,
               BlockMesh* out, float z_min, float z_max) {
  Neighbourhood nb;
  meshBlockWith(layer, block_index, config, z_min, z_max, &nb, out);
}

namespace {

void checkMesherArguments(const TsdfLayer* layer, const MesherConfig& config) {
  if (layer == nullptr) throw std::invalid_argument("mesh integrator: no TSDF layer");
  if (!(config.max_crossing_jump_voxels >= 0.0f)) {
    throw std::invalid_argument("mesh integrator: max_crossing_jump_voxels must be >= 0");
  }
}

}  // namespace

MeshIntegrator::MeshIntegrator(TsdfLayer* layer, MesherConfig config)
    : mutable_layer_(layer), layer_(layer), config_(config) {
  checkMesherArguments(layer, config_);
}

MeshIntegrator::MeshIntegrator(const TsdfLayer* layer, MesherConfig config)
    : mutable_layer_(nullptr), layer_(layer), config_(config) {
  checkMesherArguments(layer, config_);
}

void MeshIntegrator::clear() {
  meshes_.clear();
  changed_.clear();
  remeshed_ = 0;
}

void MeshIntegrator::update(bool only_updated_blocks, bool clear_flags) {
  changed_.clear();
  std::vector<Index3> todo;
  std::vector<Index3> updated;
  std::unordered_set<Index3, Index3Hash> normals_only;
  if (only_updated_blocks) {
    updated = layer_->updatedBlocks(kMesh);
    // Block N's cubes read the voxels of N + {0, 1}^3: a changed block B is
    // re-meshed with B + {-1, 0}^3. The gradients at N's lower faces also read
    // N + o with one component of o -1 and the others 0 or 1: the 12 blocks B + o
    // with one component +1 and the others -1 or 0 get those normals refreshed.
    std::unordered_set<Index3, Index3Hash> affected;
    for (const Index3& b : updated) {
      for (int i = 0; i < 27; ++i) {
        const Index3 o(i % 3 - 1, (i / 3) % 3 - 1, i / 9 - 1);
        const long up = (o.array() == 1).count();
        if (up == 0) affected.insert(b + o);
        if (up == 1) normals_only.insert(b + o);
      }
    }
    for (const Index3& b : affected) normals_only.erase(b);
    for (const Index3& b : affected) {
      if (layer_->block(b) != nullptr) {
        todo.push_back(b);
      } else if (meshes_.erase(b) > 0) {
        changed_.push_back(b);
      }
    }
  } else {
    todo = layer_->blockIndices();
    for (auto it = meshes_.begin(); it != meshes_.end();) {
      if (layer_->block(it->first) == nullptr) {
        changed_.push_back(it->first);
        it = meshes_.erase(it);
      } else {
        ++it;
      }
    }
  }
  meshBlocks(todo);
  for (const Index3& b : normals_only) {
    const auto it = meshes_.find(b);
    if (it == meshes_.end() || layer_->block(b) == nullptr) continue;
    refreshLowerNormals(*layer_, config_.min_weight, &it->second);
    changed_.push_back(b);
  }
  if (config_.colour_mode == MeshColourMode::kHeight) updateHeightColours();
  const auto lexicographic = [](const Index3& a, const Index3& b) -> bool {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  std::sort(changed_.begin(), changed_.end(), lexicographic);
  changed_.erase(std::unique(changed_.begin(), changed_.end()), changed_.end());
  remeshed_ = todo.size();
  if (clear_flags && mutable_layer_ != nullptr) {
    if (only_updated_blocks) {
      for (const Index3& b : updated) mutable_layer_->block(b)->clearUpdated(kMesh);
    } else {
      mutable_layer_->clearUpdated(kMesh);
    }
  }
}

void MeshIntegrator::meshBlocks(std::vector<Index3> blocks) {
  // In z, y, x order and in runs per thread, consecutive blocks are neighbours in
  // x and find the voxels they share still in the cache.
  std::sort(blocks.begin(), blocks.end(), [](const Index3& a, const Index3& b) -> bool {
    return std::make_tuple(a.z(), a.y(), a.x()) < std::make_tuple(b.z(), b.y(), b.x());
  });
  const bool fixed_range = config_.height_min < config_.height_max;
  const float z_min = fixed_range ? config_.height_min : colour_z_min_;
  const float z_max = fixed_range ? config_.height_max : colour_z_max_;
  std::vector<BlockMesh> results(blocks.size());
  std::atomic<size_t> next{0};
  const auto work = [&]() {
    Neighbourhood nb;
    BlockMesh mesh;  // built here, not in `results`, whose neighbours other threads write
    const size_t run = 8;
    for (size_t start = next.fetch_add(run); start < blocks.size(); start = next.fetch_add(run)) {
      for (size_t i = start; i < std::min(start + run, blocks.size()); ++i) {
        meshBlockWith(*layer_, blocks[i], config_, z_min, z_max, &nb, &mesh);
        results[i] = std::move(mesh);
      }
    }
  };
  int threads = config_.num_threads > 0 ? config_.num_threads
                                        : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, static_cast<int>(blocks.size() / 4) + 1);
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  for (size_t i = 0; i < blocks.size(); ++i) {
    if (results[i].empty()) {
      if (meshes_.erase(blocks[i]) > 0) changed_.push_back(blocks[i]);
    } else {
      meshes_[blocks[i]] = std::move(results[i]);
      changed_.push_back(blocks[i]);
    }
  }
}

void MeshIntegrator::updateHeightColours() {
  if (config_.height_min < config_.height_max) return;
  bool first = true;
  float z_min = 0.0f, z_max = 0.0f;
  for (const auto& kv : meshes_) {
    z_min = first ? kv.second.z_min : std::min(z_min, kv.second.z_min);
    z_max = first ? kv.second.z_max : std::max(z_max, kv.second.z_max);
    first = false;
  }
  const bool range_changed = z_min != colour_z_min_ || z_max != colour_z_max_;
  colour_z_min_ = z_min;
  colour_z_max_ = z_max;
  const auto recolour = [z_min, z_max](BlockMesh* m) {
    for (size_t i = 0; i < m->vertices.size(); ++i) {
      m->colours[i] = heightColour(m->vertices[i].z(), z_min, z_max);
    }
  };
  // Blocks meshed just now used the previous range: right unless it changed.
  if (!range_changed) return;
  for (auto& kv : meshes_) {
    recolour(&kv.second);
    changed_.push_back(kv.first);
  }
}

const BlockMesh* MeshIntegrator::blockMesh(const Index3& block_index) const {
  const auto it = meshes_.find(block_index);
  return it == meshes_.end() ? nullptr : &it->second;
}

std::vector<Index3> MeshIntegrator::blockIndices() const {
  std::vector<Index3> out;
  out.reserve(meshes_.size());
  for (const auto& kv : meshes_) out.push_back(kv.first);
  std::sort(out.begin(), out.end(), [](const Index3& a, const Index3& b) -> bool {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  return out;
}

size_t MeshIntegrator::triangleCount() const {
  size_t count = 0;
  for (const auto& kv : meshes_) count += kv.second.triangles.size();
  return count;
}

common::TriangleMesh MeshIntegrator::combinedMesh() const {
  common::TriangleMesh mesh;
  size_t vertex_count = 0, triangle_count = 0;
  for (const auto& kv : meshes_) {
    vertex_count += kv.second.vertices.size();
    triangle_count += kv.second.triangles.size();
  }
  const bool coloured = config_.colour_mode != MeshColourMode::kNone;
  common::PointCloud& v = mesh.vertices;
  v.points.reserve(vertex_count);
  v.normals.reserve(vertex_count);
  if (coloured) v.colors.reserve(vertex_count);
  mesh.triangles.reserve(triangle_count);
  std::unordered_map<EdgeKey, int, EdgeKeyHash> welded;
  welded.reserve(vertex_count / 4);
  std::vector<int> remap;
  for (const Index3& b : blockIndices()) {
    const BlockMesh& m = meshes_.at(b);
    remap.resize(m.vertices.size());
    for (size_t i = 0; i < m.vertices.size(); ++i) {
      // Cubes of other blocks share an edge only when it starts on a lower face
      // of its block across the edge's axis; the others need no lookup.
      const EdgeKey& e = m.edges[i];
      Index3 across = layer_->localIndexOfGlobal(e.voxel);
      across[e.axis] = 1;
      if ((across.array() == 0).any()) {
        const auto inserted = welded.try_emplace(e, static_cast<int>(v.points.size()));
        remap[i] = inserted.first->second;
        if (!inserted.second) continue;
      } else {
        remap[i] = static_cast<int>(v.points.size());
      }
      v.points.push_back(m.vertices[i]);
      v.normals.push_back(m.normals[i]);
      if (coloured) v.colors.push_back(m.colours[i]);
    }
    for (const auto& t : m.triangles) {
      mesh.triangles.emplace_back(remap[t[0]], remap[t[1]], remap[t[2]]);
    }
  }
  v.width = static_cast<uint32_t>(v.points.size());
  v.height = 1;
  return mesh;
}

}  // namespace tsdf
}  // namespace hull_modelling
