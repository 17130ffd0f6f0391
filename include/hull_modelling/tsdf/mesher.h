#pragma once

// Incremental marching cubes on the TSDF layer.
//
// A cube joins the centres of 8 voxels g + {0, 1}^3 and belongs to the block of g,
// its lowest corner, so every cube is meshed exactly once. A vertex lies on a
// lattice edge (the global index of its lower end and an axis); vertices on the
// same edge are one vertex, in a block mesh and, welded, in the combined mesh.
// Triangles wind counter-clockwise seen from the free side (distance > 0) and the
// normals follow the TSDF gradient, out towards free space.

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/tsdf/layer.h"

namespace hull_modelling {
namespace tsdf {

enum class MeshColourMode {
  kFused,      ///< the fused voxel colour
  kIntensity,  ///< grey from the fused intensity
  kHeight,     ///< a colour map over z
  kNone,       ///< no vertex colours
};

struct MesherConfig {
  /// A cube is meshed only when all 8 corner voxels have at least this weight.
  float min_weight = 1e-4f;
  /// A cube is not meshed when the surface crosses one of its edges between
  /// distances that differ by more than this many voxels: a distance field
  /// changes by at most one voxel along an edge, so such a crossing joins views
  /// that disagree (the far side of a thin part, an edge seen from both sides).
  /// Meant for fields of Euclidean distances (IntegratorConfig::normal_distance):
  /// projective distances change faster at oblique incidence. 0: off.
  float max_crossing_jump_voxels = 0.0f;
  MeshColourMode colour_mode = MeshColourMode::kFused;
  /// Intensity mapped to black and white in kIntensity mode.
  float intensity_min = 0.0f;
  float intensity_max = 255.0f;
  /// The z range of the colour map in kHeight mode; when height_min >= height_max
  /// it is the z range of the whole mesh.
  float height_min = 0.0f;
  float height_max = 0.0f;
  /// Threads used by update(); 0 for one per core.
  int num_threads = 0;

  /// With IntegratorConfig::forLidar (normal distances): crossings that jump by
  /// more than two voxels are not meshed.
  static MesherConfig forLidar() {
    MesherConfig c;
    c.max_crossing_jump_voxels = 2.0f;
    return c;
  }
};

/// A lattice edge: the global index of its lower voxel and its axis (0 x, 1 y, 2 z).
struct EdgeKey {
  Index3 voxel = Index3::Zero();
  int axis = 0;
  bool operator==(const EdgeKey& o) const { return axis == o.axis && voxel == o.voxel; }
};

struct EdgeKeyHash {
  size_t operator()(const EdgeKey& e) const {
    return Index3Hash()(e.voxel) * 3u + static_cast<size_t>(e.axis);
  }
};

/// The mesh of the cubes of one block; vertices shared within the block.
struct BlockMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;  ///< unit, towards free space
  std::vector<common::Rgb> colours;      ///< empty in kNone mode
  std::vector<EdgeKey> edges;            ///< the lattice edge of each vertex
  std::vector<Eigen::Vector3i> triangles;
  float z_min = 0.0f, z_max = 0.0f;  ///< z range of the vertices

  bool empty() const { return triangles.empty(); }
  void clear();
};

/// Meshes the cubes of block `block_index` of `layer` into `out` (replaced). Colours
/// in kHeight mode use [z_min, z_max].
void meshBlock(const TsdfLayer& layer, const Index3& block_index, const MesherConfig& config,
               BlockMesh* out, float z_min = 0.0f, float z_max = 1.0f);

/// The colour map of kHeight mode: blue at z_min through cyan, green and yellow to
/// red at z_max (clamped outside).
common::Rgb heightColour(float z, float z_min, float z_max);

class MeshIntegrator {
 public:
  /// Keeps the layer pointer; update() may clear the blocks' kMesh flags.
  /// Throws std::invalid_argument on a null layer or a negative (or NaN)
  /// max_crossing_jump_voxels.
  MeshIntegrator(TsdfLayer* layer, MesherConfig config = MesherConfig());
  /// A read-only layer: update() never clears flags (the owner does).
  MeshIntegrator(const TsdfLayer* layer, MesherConfig config = MesherConfig());

  /// Re-meshes the blocks whose kMesh flag is set and the 7 below each (whose
  /// cubes reach into it), and refreshes the normals of the 12 whose vertex
  /// gradients read it across a lower face; or re-meshes every block when
  /// !only_updated_blocks. The result equals a full re-mesh. Clears the flags of
  /// the blocks it consumed when clear_flags and the layer is mutable.
  void update(bool only_updated_blocks = true, bool clear_flags = true);

  /// The mesh of a block, or nullptr when the block has no triangles.
  const BlockMesh* blockMesh(const Index3& block_index) const;
  /// The blocks that have triangles, sorted.
  std::vector<Index3> blockIndices() const;
  /// The blocks whose mesh was rebuilt, recoloured or removed by the last update()
  /// (sorted); a removed one has blockMesh() == nullptr.
  const std::vector<Index3>& changedBlocks() const { return changed_; }
  /// Blocks meshed by the last update() (not counting normal refreshes).
  size_t remeshedCount() const { return remeshed_; }

  /// All block meshes in one, vertices welded across blocks (one per lattice edge).
  common::TriangleMesh combinedMesh() const;
  size_t triangleCount() const;

  void clear();
  const MesherConfig& config() const { return config_; }

 private:
  void meshBlocks(std::vector<Index3> blocks);
  void updateHeightColours();

  TsdfLayer* mutable_layer_;
  const TsdfLayer* layer_;
  MesherConfig config_;
  std::unordered_map<Index3, BlockMesh, Index3Hash> meshes_;
  std::vector<Index3> changed_;
  size_t remeshed_ = 0;
  float colour_z_min_ = 0.0f, colour_z_max_ = 0.0f;
};

}  // namespace tsdf
}  // namespace hull_modelling
