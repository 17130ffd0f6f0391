#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <tuple>

#include <Eigen/Geometry>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"
#include "test_support.h"

using namespace hull_modelling;
using namespace hull_modelling::tsdf;

namespace {

using Sdf = std::function<float(const Eigen::Vector3f&)>;

// Observes every voxel whose centre lies in [lo, hi]: distance from `sdf`
// truncated at `trunc_voxels`, weight 1, a fixed colour and intensity.
void fillLayer(TsdfLayer* layer, const Sdf& sdf, const Eigen::Vector3f& lo,
               const Eigen::Vector3f& hi, float trunc_voxels = 3.0f) {
  const float trunc = trunc_voxels * layer->voxelSize();
  const Index3 g0 = layer->globalIndexOf(lo), g1 = layer->globalIndexOf(hi);
  for (int z = g0.z(); z <= g1.z(); ++z) {
    for (int y = g0.y(); y <= g1.y(); ++y) {
      for (int x = g0.x(); x <= g1.x(); ++x) {
        const Index3 g(x, y, z);
        const Eigen::Vector3f c = layer->voxelCentre(g);
        if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) continue;
        TsdfVoxel* v = layer->voxel(g, true);
        v->distance = std::clamp(sdf(c), -trunc, trunc);
        v->weight = 1.0f;
        v->intensity = 100.0f;
        v->r = 200;
        v->g = 100;
        v->b = 50;
        layer->block(layer->blockIndexOfGlobal(g))->updated = true;
      }
    }
  }
}

float sphereSdf(const Eigen::Vector3f& p) { return p.norm() - 1.0f; }

const Eigen::Vector3f kBoxCentre(0.03f, -0.02f, 0.01f);
const Eigen::Vector3f kBoxHalf(0.62f, 0.41f, 0.33f);

float boxSdf(const Eigen::Vector3f& p) {
  const Eigen::Vector3f q = (p - kBoxCentre).cwiseAbs() - kBoxHalf;
  return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f);
}

struct Topology {
  size_t boundary_edges = 0;      // directed edges without their reverse
  size_t overused_edges = 0;      // directed edges used more than once
  size_t duplicate_vertices = 0;  // vertices at the position of another
};

Topology topology(const common::TriangleMesh& mesh) {
  Topology t;
  std::map<std::pair<int, int>, int> directed;
  for (const auto& tri : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++directed[{tri[k], tri[(k + 1) % 3]}];
  }
  for (const auto& kv : directed) {
    if (kv.second > 1) ++t.overused_edges;
    if (directed.count({kv.first.second, kv.first.first}) == 0) ++t.boundary_edges;
  }
  std::set<std::tuple<float, float, float>> positions;
  for (const auto& p : mesh.vertices.points) positions.emplace(p.x(), p.y(), p.z());
  t.duplicate_vertices = mesh.vertices.size() - positions.size();
  return t;
}

Eigen::Vector3f faceNormal(const common::TriangleMesh& m, const Eigen::Vector3i& t) {
  const auto& p = m.vertices.points;
  return (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
}

double area(const common::TriangleMesh& m) {
  double a = 0.0;
  for (const auto& t : m.triangles) a += 0.5 * faceNormal(m, t).norm();
  return a;
}

// Enclosed volume by the divergence theorem; positive for outward winding.
double volume(const common::TriangleMesh& m) {
  double v = 0.0;
  const auto& p = m.vertices.points;
  for (const auto& t : m.triangles) v += p[t[0]].dot(p[t[1]].cross(p[t[2]])) / 6.0;
  return v;
}

// Triangles whose winding disagrees with their vertex normals.
size_t misorientedTriangles(const common::TriangleMesh& m) {
  size_t bad = 0;
  const auto& n = m.vertices.normals;
  for (const auto& t : m.triangles) {
    if (faceNormal(m, t).dot(n[t[0]] + n[t[1]] + n[t[2]]) <= 0.0f) ++bad;
  }
  return bad;
}

void expectSameMesh(const common::TriangleMesh& a, const common::TriangleMesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) {
    ASSERT_EQ(a.vertices.points[i], b.vertices.points[i]) << i;
    ASSERT_EQ(a.vertices.normals[i], b.vertices.normals[i]) << i;
  }
  ASSERT_EQ(a.vertices.colors, b.vertices.colors);
  for (size_t i = 0; i < a.triangles.size(); ++i) ASSERT_EQ(a.triangles[i], b.triangles[i]) << i;
}

common::TriangleMesh meshSphere(float voxel_size, int voxels_per_side) {
  TsdfLayer layer(voxel_size, voxels_per_side);
  fillLayer(&layer, sphereSdf, Eigen::Vector3f::Constant(-1.3f), Eigen::Vector3f::Constant(1.3f));
  MeshIntegrator mesher(&layer);
  mesher.update();
  return mesher.combinedMesh();
}

}  // namespace

TEST(MesherSphere, VerticesLieOnTheSurfaceOfAClosedOutwardMesh) {
  const float h = 0.05f;
  const common::TriangleMesh mesh = meshSphere(h, 8);
  ASSERT_GT(mesh.triangles.size(), 10000u);
  EXPECT_NO_THROW(mesh.validate());
  ASSERT_EQ(mesh.vertices.normals.size(), mesh.vertices.size());
  ASSERT_EQ(mesh.vertices.colors.size(), mesh.vertices.size());

  double max_error = 0.0, sum_error = 0.0;
  float min_normal_dot = 1.0f;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f& p = mesh.vertices.points[i];
    const double e = std::abs(p.norm() - 1.0);
    max_error = std::max(max_error, e);
    sum_error += e;
    min_normal_dot = std::min(min_normal_dot, mesh.vertices.normals[i].dot(p.normalized()));
    EXPECT_NEAR(mesh.vertices.normals[i].norm(), 1.0f, 1e-5f);
  }
  // Linear interpolation of |p| - 1 along a 0.05 m edge errs by at most h^2 / 8.
  EXPECT_LT(max_error, 0.02 * h);
  EXPECT_LT(sum_error / mesh.vertices.size(), 0.01 * h);
  EXPECT_GT(min_normal_dot, 0.99f);

  const Topology t = topology(mesh);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.overused_edges, 0u);
  EXPECT_EQ(t.duplicate_vertices, 0u);
  EXPECT_EQ(misorientedTriangles(mesh), 0u);
  for (const auto& tri : mesh.triangles) {
    ASSERT_GT(faceNormal(mesh, tri).dot(mesh.vertices.points[tri[0]]), 0.0f);
  }
  // A closed genus-0 surface: V - E + F = 2, with E = 3F / 2.
  EXPECT_EQ(static_cast<long>(mesh.vertices.size()) - static_cast<long>(mesh.triangles.size()) / 2,
            2);
  EXPECT_NEAR(area(mesh), 4.0 * M_PI, 0.02 * 4.0 * M_PI);
  EXPECT_NEAR(volume(mesh), 4.0 / 3.0 * M_PI, 0.02 * 4.0 / 3.0 * M_PI);
}

TEST(MesherSphere, SmallBlocksGiveTheSameSeamlessMesh) {
  const common::TriangleMesh large = meshSphere(0.05f, 8);
  std::set<std::tuple<float, float, float>> reference;
  for (const auto& p : large.vertices.points) reference.emplace(p.x(), p.y(), p.z());
  for (int voxels_per_side : {2, 4}) {
    SCOPED_TRACE(voxels_per_side);
    const common::TriangleMesh small = meshSphere(0.05f, voxels_per_side);
    const Topology t = topology(small);
    EXPECT_EQ(t.boundary_edges, 0u);
    EXPECT_EQ(t.overused_edges, 0u);
    EXPECT_EQ(t.duplicate_vertices, 0u);
    // The surface does not depend on how the voxels are grouped into blocks.
    EXPECT_EQ(small.vertices.size(), large.vertices.size());
    EXPECT_EQ(small.triangles.size(), large.triangles.size());
    EXPECT_NEAR(area(small), area(large), 1e-6 * area(large));
    std::set<std::tuple<float, float, float>> positions;
    for (const auto& p : small.vertices.points) positions.emplace(p.x(), p.y(), p.z());
    EXPECT_EQ(positions, reference);
  }

  TsdfLayer layer(0.05f, 4);
  fillLayer(&layer, sphereSdf, Eigen::Vector3f::Constant(-1.3f), Eigen::Vector3f::Constant(1.3f));
  MeshIntegrator mesher(&layer);
  mesher.update();
  EXPECT_GT(mesher.blockIndices().size(), 400u);
  const common::TriangleMesh small = mesher.combinedMesh();
  // Per block, the vertices are those of the block's own cubes.
  size_t block_vertices = 0;
  for (const Index3& b : mesher.blockIndices()) {
    const BlockMesh* m = mesher.blockMesh(b);
    ASSERT_NE(m, nullptr);
    block_vertices += m->vertices.size();
    for (const auto& tri : m->triangles) {
      ASSERT_TRUE((tri.array() >= 0).all() && (tri.array() < int(m->vertices.size())).all());
    }
  }
  EXPECT_GT(block_vertices, small.vertices.size());  // shared at block borders before welding
}

TEST(MesherPlane, TiltedPlaneIsReproducedExactly) {
  const float h = 0.1f;
  const Eigen::Vector3f n = Eigen::Vector3f(0.2f, -0.1f, 1.0f).normalized();
  const float offset = 0.0123f;
  TsdfLayer layer(h, 8);
  fillLayer(
      &layer, [&](const Eigen::Vector3f& p) -> float { return n.dot(p) - offset; },
      Eigen::Vector3f(-1.0f, -1.0f, -0.5f), Eigen::Vector3f(1.0f, 1.0f, 0.5f));
  MeshIntegrator mesher(&layer);
  mesher.update();
  const common::TriangleMesh mesh = mesher.combinedMesh();
  ASSERT_GT(mesh.triangles.size(), 500u);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    EXPECT_NEAR(n.dot(mesh.vertices.points[i]) - offset, 0.0f, 1e-5f);
    EXPECT_GT(mesh.vertices.normals[i].dot(n), 0.9999f);
  }
  EXPECT_EQ(misorientedTriangles(mesh), 0u);
  const Topology t = topology(mesh);
  EXPECT_EQ(t.overused_edges, 0u);
  EXPECT_EQ(t.duplicate_vertices, 0u);
  EXPECT_GT(t.boundary_edges, 0u);  // an open patch
  // The cubes span the voxel centres from -0.95 to 0.95 in x and y.
  EXPECT_NEAR(area(mesh), 1.9 * 1.9 / n.z(), 1e-4);
}

TEST(MesherBox, BoxIsClosedWithTheRightVolume) {
  const float h = 0.05f;
  TsdfLayer layer(h, 8);
  fillLayer(&layer, boxSdf, Eigen::Vector3f::Constant(-0.9f), Eigen::Vector3f::Constant(0.9f));
  MeshIntegrator mesher(&layer);
  mesher.update();
  const common::TriangleMesh mesh = mesher.combinedMesh();
  const Topology t = topology(mesh);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.overused_edges, 0u);
  EXPECT_EQ(t.duplicate_vertices, 0u);
  EXPECT_EQ(misorientedTriangles(mesh), 0u);
  const double box_volume = 8.0 * kBoxHalf.prod();
  EXPECT_NEAR(volume(mesh), box_volume, 0.02 * box_volume);
  double sum_error = 0.0, max_error = 0.0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f& p = mesh.vertices.points[i];
    const double e = std::abs(boxSdf(p));
    sum_error += e;
    max_error = std::max(max_error, e);
    // Well inside a face the field is linear: exact position, face normal.
    const Eigen::Vector3f q = (p - kBoxCentre).cwiseAbs() - kBoxHalf;
    int face = 0;
    q.maxCoeff(&face);
    std::vector<float> others;
    for (int a = 0; a < 3; ++a) {
      if (a != face) others.push_back(q[a]);
    }
    if (others[0] < -4 * h && others[1] < -4 * h) {
      EXPECT_NEAR(e, 0.0, 1e-5);
      const float sign = p[face] > kBoxCentre[face] ? 1.0f : -1.0f;
      EXPECT_GT(mesh.vertices.normals[i][face] * sign, 0.9999f);
    }
  }
  EXPECT_LT(sum_error / mesh.vertices.size(), 0.02 * h);
  EXPECT_LT(max_error, 0.25 * h);  // near the box's edges the field is not linear
}

TEST(MesherTopology, RandomFieldsGiveClosedOrientedMeshes) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int trial = 0; trial < 5; ++trial) {
    TsdfLayer layer(0.1f, 4);
    // Random signs everywhere, all 256 cases, positive on the outer shell so that
    // the surface is closed.
    for (int z = 0; z < 12; ++z) {
      for (int y = 0; y < 12; ++y) {
        for (int x = 0; x < 12; ++x) {
          TsdfVoxel* v = layer.voxel(Index3(x, y, z), true);
          const bool shell = std::min({x, y, z}) == 0 || std::max({x, y, z}) == 11;
          v->distance = shell ? 1.0f : u(rng);
          v->weight = 1.0f;
        }
      }
    }
    MesherConfig config;
    config.colour_mode = MeshColourMode::kNone;
    MeshIntegrator mesher(&layer, config);
    mesher.update(false);
    const common::TriangleMesh mesh = mesher.combinedMesh();
    ASSERT_GT(mesh.triangles.size(), 1000u);
    EXPECT_TRUE(mesh.vertices.colors.empty());
    const Topology t = topology(mesh);
    EXPECT_EQ(t.boundary_edges, 0u) << trial;
    EXPECT_EQ(t.overused_edges, 0u) << trial;
    EXPECT_EQ(t.duplicate_vertices, 0u) << trial;
    EXPECT_GT(volume(mesh), 0.0);  // the inside is enclosed, the triangles face out
  }
}

TEST(MesherIncremental, RemeshesTheChangedBlockAndItsNeighboursOnly) {
  TsdfLayer layer(0.05f, 8);
  fillLayer(&layer, sphereSdf, Eigen::Vector3f::Constant(-1.3f), Eigen::Vector3f::Constant(1.3f));
  MeshIntegrator mesher(&layer);
  mesher.update();
  EXPECT_EQ(mesher.remeshedCount(), layer.blockCount());
  EXPECT_TRUE(layer.updatedBlocks(kMesh).empty());
  EXPECT_EQ(layer.updatedBlocks(kEsdf).size(), layer.blockCount());  // not the mesher's
  const common::TriangleMesh before = mesher.combinedMesh();
  mesher.update();
  EXPECT_EQ(mesher.remeshedCount(), 0u);
  EXPECT_TRUE(mesher.changedBlocks().empty());

  // A bump on the surface inside one block near the north pole.
  const Index3 changed = layer.blockIndexOfGlobal(layer.globalIndexOf({0.1f, 0.1f, 1.0f}));
  Block* block = layer.block(changed);
  ASSERT_NE(block, nullptr);
  for (auto& v : block->voxels()) v.distance -= 0.02f;
  block->updated = true;
  mesher.update();
  // The block and the 7 whose cubes reach into it from below; the 12 whose vertex
  // gradients read it across a face only get new normals.
  EXPECT_EQ(mesher.remeshedCount(), 8u);
  EXPECT_LE(mesher.changedBlocks().size(), 20u);
  EXPECT_GE(mesher.changedBlocks().size(), 8u);
  for (const Index3& b : mesher.changedBlocks()) {
    EXPECT_LE((b - changed).cwiseAbs().maxCoeff(), 1);
    EXPECT_LE(((b - changed).array() == 1).count(), 1);
  }
  EXPECT_FALSE(block->isUpdated(kMesh));
  EXPECT_TRUE(block->isUpdated(kEsdf));
  const common::TriangleMesh incremental = mesher.combinedMesh();
  EXPECT_FALSE(incremental.vertices.points == before.vertices.points);

  MeshIntegrator full(static_cast<const TsdfLayer*>(&layer));
  full.update(false);
  expectSameMesh(incremental, full.combinedMesh());
  MesherConfig one_thread;
  one_thread.num_threads = 1;
  MeshIntegrator serial(static_cast<const TsdfLayer*>(&layer), one_thread);
  serial.update(false);
  expectSameMesh(incremental, serial.combinedMesh());
  const Topology t = topology(incremental);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.overused_edges, 0u);
  EXPECT_EQ(t.duplicate_vertices, 0u);

  // A const layer keeps its flags.
  block->updated = true;
  full.update();
  EXPECT_TRUE(block->isUpdated(kMesh));
  EXPECT_EQ(full.remeshedCount(), 8u);

  // Rounds of noise in a few meshed blocks: the incremental mesh stays the full one.
  std::mt19937 rng(3);
  const std::vector<Index3> meshed = mesher.blockIndices();
  std::uniform_int_distribution<size_t> pick(0, meshed.size() - 1);
  std::uniform_real_distribution<float> noise(-0.01f, 0.01f);
  for (int round = 0; round < 5; ++round) {
    for (int k = 0; k < 4; ++k) {
      Block* b = layer.block(meshed[pick(rng)]);
      for (auto& v : b->voxels()) v.distance += noise(rng);
      b->updated = true;
    }
    mesher.update();
    EXPECT_LE(mesher.remeshedCount(), 5u * 8u);
    MeshIntegrator reference(static_cast<const TsdfLayer*>(&layer));
    reference.update(false);
    expectSameMesh(mesher.combinedMesh(), reference.combinedMesh());
  }
}

TEST(MesherIncremental, UnobservedVoxelsGiveNoTriangles) {
  const float h = 0.05f;
  TsdfLayer layer(h, 8);
  fillLayer(&layer, sphereSdf, Eigen::Vector3f::Constant(-1.3f), Eigen::Vector3f::Constant(1.3f));
  MeshIntegrator mesher(&layer);
  mesher.update();
  const size_t full_triangles = mesher.triangleCount();
  const Index3 hole = layer.blockIndexOfGlobal(layer.globalIndexOf({0.1f, 0.1f, 1.0f}));
  ASSERT_NE(mesher.blockMesh(hole), nullptr);
  Block* block = layer.block(hole);
  for (auto& v : block->voxels()) v.weight = 0.0f;
  block->updated = true;
  mesher.update();
  EXPECT_EQ(mesher.blockMesh(hole), nullptr);
  EXPECT_LT(mesher.triangleCount(), full_triangles);
  const auto& changed = mesher.changedBlocks();
  EXPECT_NE(std::find(changed.begin(), changed.end(), hole), changed.end());

  // No vertex on an edge that touches the hole's voxels.
  const Eigen::Vector3f lo = layer.voxelCentre(hole * 8);
  const Eigen::Vector3f hi = layer.voxelCentre(hole * 8 + Index3::Constant(7));
  const common::TriangleMesh mesh = mesher.combinedMesh();
  for (const auto& p : mesh.vertices.points) {
    EXPECT_FALSE((p.array() > lo.array()).all() && (p.array() < hi.array()).all());
  }
  const Topology t = topology(mesh);
  EXPECT_GT(t.boundary_edges, 0u);  // the hole's rim
  EXPECT_EQ(t.overused_edges, 0u);

  // Voxels below min_weight count as unobserved.
  MesherConfig strict;
  strict.min_weight = 1.5f;
  MeshIntegrator none(&layer, strict);
  none.update(false);
  EXPECT_EQ(none.triangleCount(), 0u);
  EXPECT_TRUE(none.blockIndices().empty());
  EXPECT_TRUE(none.combinedMesh().triangles.empty());
}

TEST(MesherColour, ColoursFollowTheMode) {
  TsdfLayer layer(0.05f, 8);
  fillLayer(&layer, sphereSdf, Eigen::Vector3f::Constant(-1.3f), Eigen::Vector3f::Constant(1.3f));
  MesherConfig config;
  MeshIntegrator fused(static_cast<const TsdfLayer*>(&layer), config);
  fused.update(false);
  for (const auto& c : fused.combinedMesh().vertices.colors) {
    ASSERT_EQ(c, (common::Rgb{200, 100, 50}));
  }

  config.colour_mode = MeshColourMode::kIntensity;
  config.intensity_max = 250.0f;
  MeshIntegrator grey(static_cast<const TsdfLayer*>(&layer), config);
  grey.update(false);
  for (const auto& c : grey.combinedMesh().vertices.colors) {
    ASSERT_EQ(c, (common::Rgb{102, 102, 102}));
  }

  config.colour_mode = MeshColourMode::kHeight;
  MeshIntegrator height(static_cast<const TsdfLayer*>(&layer), config);
  height.update(false);
  const common::TriangleMesh mesh = height.combinedMesh();
  const auto& pts = mesh.vertices.points;
  const auto low = std::min_element(pts.begin(), pts.end(),
                                    [](const auto& a, const auto& b) { return a.z() < b.z(); });
  const auto high = std::max_element(pts.begin(), pts.end(),
                                     [](const auto& a, const auto& b) { return a.z() < b.z(); });
  EXPECT_EQ(mesh.vertices.colors[low - pts.begin()], (common::Rgb{0, 0, 255}));
  EXPECT_EQ(mesh.vertices.colors[high - pts.begin()], (common::Rgb{255, 0, 0}));
  EXPECT_EQ(heightColour(0.5f, 0.0f, 1.0f), (common::Rgb{0, 255, 0}));
  // The colours match a block-wise view: the range is the whole mesh's.
  for (const Index3& b : height.blockIndices()) {
    const BlockMesh* m = height.blockMesh(b);
    for (size_t i = 0; i < m->vertices.size(); ++i) {
      ASSERT_EQ(m->colours[i], heightColour(m->vertices[i].z(), pts[low - pts.begin()].z(),
                                            pts[high - pts.begin()].z()));
    }
  }
}

TEST(MesherIo, PlyRoundTripKeepsTheMesh) {
  const common::TriangleMesh mesh = meshSphere(0.1f, 8);
  test::TempDir dir;
  common::writePly(dir.file("mesh.ply"), mesh);
  const common::TriangleMesh back = common::readPly(dir.file("mesh.ply"));
  EXPECT_EQ(back.vertices.size(), mesh.vertices.size());
  EXPECT_EQ(back.triangles.size(), mesh.triangles.size());
  EXPECT_EQ(back.vertices.normals.size(), mesh.vertices.size());
  EXPECT_EQ(back.vertices.colors.size(), mesh.vertices.size());
  EXPECT_EQ(back.triangles, mesh.triangles);
  const Topology t = topology(back);
  EXPECT_EQ(t.boundary_edges, 0u);
  EXPECT_EQ(t.duplicate_vertices, 0u);
}

TEST(MesherConfigTest, RejectsANullLayer) {
  EXPECT_THROW(MeshIntegrator(static_cast<TsdfLayer*>(nullptr)), std::invalid_argument);
}

TEST(MesherDiscontinuity, AJumpAcrossZeroIsSkippedAndARealCrossingKept) {
  // For y < 0 a plane x = 0.0123 (slope 1); for y > 0 a jump from +0.3 m to
  // -0.3 m at x = 0, as where the rays of two sides meet behind a thin part.
  const float h = 0.1f;
  const auto field = [](const Eigen::Vector3f& p) -> float {
    if (p.y() < 0.0f) return p.x() - 0.0123f;
    return p.x() < 0.0f ? 0.3f : -0.3f;
  };
  TsdfLayer layer(h, 8);
  fillLayer(&layer, field, Eigen::Vector3f(-0.8f, -0.8f, -0.4f), Eigen::Vector3f(0.8f, 0.8f, 0.4f),
            4.0f);
  MesherConfig all;
  all.colour_mode = MeshColourMode::kNone;
  MesherConfig skipping = all;
  skipping.max_crossing_jump_voxels = 2.0f;
  MeshIntegrator plain(static_cast<const TsdfLayer*>(&layer), all);
  MeshIntegrator filtered(static_cast<const TsdfLayer*>(&layer), skipping);
  plain.update(false);
  filtered.update(false);
  const common::TriangleMesh a = plain.combinedMesh();
  const common::TriangleMesh b = filtered.combinedMesh();

  // Without the filter both crossings are meshed.
  const auto count = [](const common::TriangleMesh& m, bool jump_side) {
    size_t n = 0;
    for (const auto& p : m.vertices.points) n += (p.y() > 0.0f) == jump_side;
    return n;
  };
  EXPECT_GT(count(a, true), 50u);
  EXPECT_GT(count(a, false), 50u);
  // With it the jump is gone; the cubes of the plane away from the seam (whose
  // edges across y = 0 join the two fields) stay exactly as they were.
  EXPECT_EQ(count(b, true), 0u);
  std::set<std::tuple<float, float, float>> kept, reference;
  for (const auto& p : b.vertices.points) kept.emplace(p.x(), p.y(), p.z());
  for (const auto& p : a.vertices.points) {
    if (p.y() < -h) reference.emplace(p.x(), p.y(), p.z());
  }
  for (const auto& p : reference) EXPECT_EQ(kept.count(p), 1u);
  for (const auto& p : b.vertices.points) EXPECT_NEAR(p.x(), 0.0123f, 1e-5f);

  MesherConfig bad;
  bad.max_crossing_jump_voxels = -1.0f;
  EXPECT_THROW(MeshIntegrator(&layer, bad), std::invalid_argument);
  bad.max_crossing_jump_voxels = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(MeshIntegrator(static_cast<const TsdfLayer*>(&layer), bad), std::invalid_argument);
}

TEST(MesherDiscontinuity, ASteepButContinuousFieldIsKept) {
  // A sphere of radius 1: every crossing changes by at most one voxel per voxel,
  // so the filter at 1.5 voxels leaves the closed mesh as it was.
  TsdfLayer layer(0.05f, 8);
  fillLayer(&layer, sphereSdf, Eigen::Vector3f::Constant(-1.3f), Eigen::Vector3f::Constant(1.3f));
  MesherConfig config;
  config.max_crossing_jump_voxels = 1.5f;
  MeshIntegrator filtered(static_cast<const TsdfLayer*>(&layer), config);
  filtered.update(false);
  MeshIntegrator plain(static_cast<const TsdfLayer*>(&layer));
  plain.update(false);
  expectSameMesh(filtered.combinedMesh(), plain.combinedMesh());
}
