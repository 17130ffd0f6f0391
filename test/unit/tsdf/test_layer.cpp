#include <cstring>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"

using namespace hull_modelling::tsdf;

TEST(TsdfLayer, IndicesFollowFloorDivisionAcrossZero) {
  TsdfLayer layer(0.1f, 8);
  EXPECT_FLOAT_EQ(layer.blockSize(), 0.8f);
  EXPECT_EQ(layer.globalIndexOf({0.05f, -0.05f, 0.79f}), Index3(0, -1, 7));
  EXPECT_EQ(layer.blockIndexOfGlobal(Index3(7, -1, -8)), Index3(0, -1, -1));
  EXPECT_EQ(layer.blockIndexOfGlobal(Index3(8, -9, 0)), Index3(1, -2, 0));
  EXPECT_EQ(layer.localIndexOfGlobal(Index3(-1, -9, 9)), Index3(7, 7, 1));
  EXPECT_TRUE(layer.voxelCentre(Index3(-1, 0, 2)).isApprox(Eigen::Vector3f(-0.05f, 0.05f, 0.25f)));
}

TEST(TsdfLayer, BlocksAreAllocatedOnDemandAndFlaggedWhenUpdated) {
  TsdfLayer layer(0.2f, 4);
  EXPECT_EQ(layer.voxel(Index3(3, 3, 3)), nullptr);
  TsdfVoxel* v = layer.voxel(Index3(-5, 0, 1), true);
  ASSERT_NE(v, nullptr);
  v->distance = 0.3f;
  v->weight = 1.0f;
  EXPECT_EQ(layer.blockCount(), 1u);
  EXPECT_FLOAT_EQ(layer.voxel(Index3(-5, 0, 1))->distance, 0.3f);
  Block* b = layer.block(Index3(-2, 0, 0));
  ASSERT_NE(b, nullptr);
  EXPECT_TRUE(b->origin().isApprox(Eigen::Vector3f(-1.6f, 0.0f, 0.0f)));
  b->markUpdated();
  EXPECT_EQ(layer.updatedBlocks().size(), 1u);
  // Each consumer clears only its own flag.
  layer.clearUpdated(kMesh);
  EXPECT_TRUE(layer.updatedBlocks(kMesh).empty());
  EXPECT_EQ(layer.updatedBlocks(kEsdf).size(), 1u);
  EXPECT_TRUE(b->isUpdated(kMesh | kEsdf));
  EXPECT_FALSE(b->isUpdated(kMesh));
  b->clearUpdated(kEsdf);
  EXPECT_FALSE(b->isUpdated());
  b->updated = true;  // the older spelling of markUpdated()
  EXPECT_EQ(b->updated.bits(), kAllConsumers);
  layer.clearUpdated();
  EXPECT_TRUE(layer.updatedBlocks().empty());
  EXPECT_GT(layer.memoryBytes(), 64u * sizeof(TsdfVoxel));
  EXPECT_THROW(TsdfLayer(0.0f), std::invalid_argument);
}

namespace {

// Voxels compared bit for bit (padding aside).
bool sameVoxels(const Block& a, const Block& b) {
  const std::vector<TsdfVoxel>& va = a.voxels();
  const std::vector<TsdfVoxel>& vb = b.voxels();
  if (va.size() != vb.size()) return false;
  for (size_t i = 0; i < va.size(); ++i) {
    if (std::memcmp(&va[i].distance, &vb[i].distance, sizeof(float)) != 0 ||
        std::memcmp(&va[i].weight, &vb[i].weight, sizeof(float)) != 0 ||
        std::memcmp(&va[i].intensity, &vb[i].intensity, sizeof(float)) != 0 || va[i].r != vb[i].r ||
        va[i].g != vb[i].g || va[i].b != vb[i].b) {
      return false;
    }
  }
  return true;
}

bool sameLayers(const TsdfLayer& a, const TsdfLayer& b) {
  if (a.blockCount() != b.blockCount()) return false;
  for (const Index3& i : a.blockIndices()) {
    if (b.block(i) == nullptr || !sameVoxels(*a.block(i), *b.block(i))) return false;
  }
  return true;
}

// Rays from the origin to a wall at x = `wall` (sensor frame = world frame).
std::vector<Eigen::Vector3f> wallPoints(float wall) {
  std::vector<Eigen::Vector3f> points;
  for (float y = -1.0f; y <= 1.0f; y += 0.05f) {
    for (float z = -1.0f; z <= 1.0f; z += 0.05f) points.emplace_back(wall, y, z);
  }
  return points;
}

}  // namespace

TEST(TsdfLayer, CloneSharesTheVoxelsUntilEitherSideWritesOne) {
  TsdfLayer layer(0.2f, 4);
  layer.voxel(Index3(1, 2, 3), true)->distance = 0.5f;
  layer.voxel(Index3(-1, 0, 0), true)->distance = -0.25f;
  layer.block(Index3(0, 0, 0))->markUpdated();
  ASSERT_EQ(layer.blockCount(), 2u);
  EXPECT_EQ(layer.sharedBlockCount(), 0u);

  TsdfLayer snapshot = layer.clone();
  EXPECT_EQ(snapshot.voxelSize(), layer.voxelSize());
  EXPECT_EQ(snapshot.voxelsPerSide(), layer.voxelsPerSide());
  EXPECT_EQ(snapshot.blockCount(), 2u);
  EXPECT_EQ(layer.sharedBlockCount(), 2u);
  EXPECT_EQ(snapshot.sharedBlockCount(), 2u);
  EXPECT_TRUE(sameLayers(layer, snapshot));
  // Flags come along; clearing them, or reading through const access, copies nothing.
  EXPECT_EQ(snapshot.updatedBlocks(), std::vector<Index3>{Index3(0, 0, 0)});
  snapshot.clearUpdated(kMesh);
  snapshot.block(Index3(-1, 0, 0))->clearUpdated();
  const TsdfLayer& read_only = snapshot;
  EXPECT_FLOAT_EQ(read_only.voxel(Index3(1, 2, 3))->distance, 0.5f);
  EXPECT_FLOAT_EQ(read_only.block(Index3(-1, 0, 0))->voxels()[3].distance, -0.25f);
  EXPECT_EQ(snapshot.sharedBlockCount(), 2u);
  EXPECT_TRUE(layer.block(Index3(0, 0, 0))->isUpdated(kMesh));  // the original's flags stay

  // A write to the original copies that block: the snapshot keeps the old value.
  layer.voxel(Index3(1, 2, 3))->distance = 0.75f;
  EXPECT_FLOAT_EQ(layer.voxel(Index3(1, 2, 3))->distance, 0.75f);
  EXPECT_FLOAT_EQ(read_only.voxel(Index3(1, 2, 3))->distance, 0.5f);
  EXPECT_EQ(layer.sharedBlockCount(), 1u);
  EXPECT_EQ(snapshot.sharedBlockCount(), 1u);
  // So does a write to the snapshot, through Block::voxels() or allocateBlock.
  snapshot.block(Index3(-1, 0, 0))->voxels()[3].weight = 2.0f;
  EXPECT_FLOAT_EQ(layer.voxel(Index3(-1, 0, 0))->weight, 0.0f);
  EXPECT_FLOAT_EQ(snapshot.voxel(Index3(-1, 0, 0))->weight, 2.0f);
  EXPECT_EQ(layer.sharedBlockCount(), 0u);
  snapshot.allocateBlock(Index3(0, 0, 0)).voxel(Index3(0, 0, 0)).weight = 3.0f;
  EXPECT_FLOAT_EQ(read_only.block(Index3(0, 0, 0))->voxel(Index3(0, 0, 0)).weight, 3.0f);
  EXPECT_FLOAT_EQ(layer.block(Index3(0, 0, 0))->voxel(Index3(0, 0, 0)).weight, 0.0f);
  // A block allocated later in one layer is not in the other.
  layer.allocateBlock(Index3(5, 5, 5));
  EXPECT_EQ(snapshot.block(Index3(5, 5, 5)), nullptr);
  // Dropping the snapshot leaves the original's blocks unshared.
  TsdfLayer second = layer.clone();
  EXPECT_EQ(layer.sharedBlockCount(), 3u);
  second.clear();
  EXPECT_EQ(layer.sharedBlockCount(), 0u);
}

TEST(TsdfLayer, ShareBlockTakesTheVoxelsAndKeepsTheFlags) {
  TsdfLayer source(0.2f, 4), mirror(0.2f, 4);
  Block& a = source.allocateBlock(Index3(1, 0, 0));
  a.voxel(Index3(0, 1, 2)).distance = 0.125f;
  a.markUpdated();
  // A new block in the mirror: the voxels, no flags.
  Block& m = mirror.shareBlock(a);
  EXPECT_EQ(m.index(), Index3(1, 0, 0));
  EXPECT_TRUE(m.origin().isApprox(a.origin()));
  EXPECT_FALSE(m.isUpdated());
  EXPECT_TRUE(m.sharesVoxels());
  EXPECT_TRUE(sameVoxels(m, a));
  // An existing block keeps its flags and takes the new voxels.
  m.markUpdated();
  m.clearUpdated(kEsdf);
  a.voxel(Index3(0, 1, 2)).distance = 0.25f;  // copied: the mirror keeps 0.125
  EXPECT_FALSE(m.sharesVoxels());
  EXPECT_FLOAT_EQ(m.voxel(Index3(0, 1, 2)).distance, 0.125f);
  EXPECT_EQ(&mirror.shareBlock(a), &m);
  EXPECT_FLOAT_EQ(std::as_const(m).voxel(Index3(0, 1, 2)).distance, 0.25f);
  EXPECT_TRUE(m.isUpdated(kMesh));
  EXPECT_FALSE(m.isUpdated(kEsdf));
  EXPECT_EQ(mirror.blockCount(), 1u);
  // Another geometry cannot be shared.
  TsdfLayer other_voxels(0.1f, 4), other_blocks(0.2f, 8);
  EXPECT_THROW(other_voxels.shareBlock(a), std::invalid_argument);
  EXPECT_THROW(other_blocks.shareBlock(a), std::invalid_argument);
  EXPECT_THROW(m.shareVoxelsOf(other_blocks.allocateBlock(Index3(1, 0, 0))), std::invalid_argument);
}

// The integrator writes through allocateBlock and Block::voxel: a layer whose
// blocks are shared with a snapshot integrates bit for bit as one that is not,
// and the snapshot keeps the map as it was.
TEST(TsdfLayer, IntegrationIntoASharedLayerMatchesAndLeavesTheSnapshotAlone) {
  IntegratorConfig config;
  config.height_threshold = -100.0f;
  config.threads = 2;
  TsdfLayer plain(0.1f, 8), shared(0.1f, 8), first_only(0.1f, 8);
  TsdfIntegrator to_plain(&plain, config), to_shared(&shared, config),
      to_first(&first_only, config);
  const Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  for (TsdfIntegrator* i : {&to_plain, &to_shared, &to_first}) i->integrate(pose, wallPoints(2.0f));
  shared.clearUpdated();
  TsdfLayer snapshot = shared.clone();
  EXPECT_EQ(shared.sharedBlockCount(), shared.blockCount());

  // A wall nearer by one voxel and a bit: part of the blocks change.
  const Eigen::Isometry3f moved(Eigen::Translation3f(0.0f, 0.3f, 0.0f));
  to_plain.integrate(moved, wallPoints(1.87f));
  to_shared.integrate(moved, wallPoints(1.87f));
  EXPECT_TRUE(sameLayers(plain, shared));
  EXPECT_TRUE(sameLayers(snapshot, first_only));
  EXPECT_FALSE(sameLayers(snapshot, shared));
  // Exactly the blocks the second pass changed were copied.
  const size_t changed = shared.updatedBlocks().size();
  size_t new_blocks = 0;
  for (const Index3& b : shared.updatedBlocks()) new_blocks += snapshot.block(b) == nullptr;
  EXPECT_GT(changed, new_blocks);
  EXPECT_EQ(shared.sharedBlockCount(), snapshot.blockCount() - (changed - new_blocks));
}
