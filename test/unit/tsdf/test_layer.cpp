#include <gtest/gtest.h>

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
