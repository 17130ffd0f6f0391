#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "hull_modelling/leica/conversion.h"

using namespace hull_modelling::leica;
using hull_modelling::common::PointCloud;
using hull_modelling::common::Rgb;
using hull_modelling::common::TriangleMesh;

namespace {

// A 3 x 3 grid on the plane x = 10 in front of the instrument: column h at
// y = 0.1 h, row v at z = 0.1 v.
ScanPoints planeGrid(int columns = 3, int rows = 3) {
  ScanPoints p;
  for (int v = 0; v < rows; ++v) {
    for (int h = 0; h < columns; ++h) {
      p.push_back(Eigen::Vector3f(10.f, 0.1f * h, 0.1f * v), uint16_t(h + 10 * v), 0, uint16_t(h),
                  uint16_t(v));
    }
  }
  return p;
}

// Triangles as sets of (h, v) grid positions, independent of vertex order.
std::set<std::set<std::pair<int, int>>> gridTriangles(const TriangleMesh& mesh) {
  const auto* h = mesh.vertices.scalar("h_index");
  const auto* v = mesh.vertices.scalar("v_index");
  std::set<std::set<std::pair<int, int>>> out;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    std::set<std::pair<int, int>> corners;
    for (int k = 0; k < 3; ++k) {
      corners.insert({static_cast<int>(h->values[t[k]]), static_cast<int>(v->values[t[k]])});
    }
    out.insert(corners);
  }
  return out;
}

using Tri = std::set<std::pair<int, int>>;

void expectFacingOrigin(const TriangleMesh& mesh, const Eigen::Vector3f& instrument) {
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices.points[t[0]];
    const Eigen::Vector3f n =
        (mesh.vertices.points[t[1]] - a).cross(mesh.vertices.points[t[2]] - a);
    EXPECT_GT(n.dot(instrument - a), 0.f);
  }
}

}  // namespace

TEST(LeicaConversion, CloudKeepsLargeOffsetsOutOfTheFloats) {
  ScanPoints p;
  p.push_back({1.25f, -2.5f, 0.125f}, 300, 40, 5, 6, Rgb{1, 2, 3});
  p.push_back({100.f, 200.f, 3.f}, 301, 41, 7, 8, Rgb{4, 5, 6});
  const Eigen::Vector3d setup(2600000.123, 1200000.456, 412.5);
  // Frame at the setup origin: the stored floats come through untouched.
  const PointCloud same = toPointCloud(p, setup, setup);
  ASSERT_EQ(same.size(), 2u);
  EXPECT_EQ(same.points[0], Eigen::Vector3f(1.25f, -2.5f, 0.125f));
  EXPECT_EQ(same.points[1], Eigen::Vector3f(100.f, 200.f, 3.f));
  EXPECT_EQ(same.intensity, (std::vector<float>{300, 301}));
  EXPECT_EQ(same.scalar("snr")->values, (std::vector<float>{40, 41}));
  EXPECT_EQ(same.scalar("h_index")->values, (std::vector<float>{5, 7}));
  EXPECT_EQ(same.scalar("v_index")->values, (std::vector<float>{6, 8}));
  EXPECT_EQ(same.colors, p.colors);
  EXPECT_EQ(same.width, 2u);
  EXPECT_EQ(same.height, 1u);
  same.validate();
  // A frame 10 m east: the offset is applied in double.
  const PointCloud shifted = toPointCloud(p, setup, setup - Eigen::Vector3d(10, 0, 0.5));
  EXPECT_EQ(shifted.points[0], Eigen::Vector3f(11.25f, -2.5f, 0.625f));
}

TEST(LeicaConversion, MergedCloudJoinsSetups) {
  Export e;
  for (int s = 0; s < 2; ++s) {
    InstrumentSetup setup;
    setup.station = Eigen::Vector3d(2600000.0 + 5 * s, 1200000.0, 400.0);
    setup.instrument_height = 1.5;
    Scan scan;
    scan.start_time = 100.0 + s;
    scan.loaded = true;
    scan.points.push_back({1, 1, 1}, 1, 2, 3, 4,
                          s == 0 ? std::optional<Rgb>(Rgb{9, 9, 9}) : std::nullopt);
    setup.scans.push_back(scan);
    e.setups.push_back(setup);
  }
  const PointCloud merged = mergedCloud(e, e.defaultOrigin());
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_EQ(merged.points[0], Eigen::Vector3f(1, 1, 1));
  EXPECT_EQ(merged.points[1], Eigen::Vector3f(6, 1, 1));
  EXPECT_TRUE(merged.colors.empty());  // the second scan has none
  EXPECT_EQ(merged.stamp, 100.0);
  EXPECT_EQ(merged.scalar("snr")->values.size(), 2u);
  merged.validate();
}

TEST(LeicaConversion, GridMeshOfAFullGrid) {
  const ScanPoints p = planeGrid();
  const TriangleMesh mesh = gridMesh(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  mesh.validate();
  EXPECT_EQ(mesh.vertices.size(), 9u);
  EXPECT_EQ(mesh.triangles.size(), 8u);
  const auto tris = gridTriangles(mesh);
  EXPECT_EQ(tris.size(), 8u);
  // Cell (0, 0) is split along its (0,0)-(1,1) diagonal.
  EXPECT_TRUE(tris.count(Tri{{0, 0}, {1, 0}, {1, 1}}));
  EXPECT_TRUE(tris.count(Tri{{0, 0}, {1, 1}, {0, 1}}));
  EXPECT_TRUE(tris.count(Tri{{1, 1}, {2, 1}, {2, 2}}));
  expectFacingOrigin(mesh, Eigen::Vector3f::Zero());
}

TEST(LeicaConversion, GridMeshFacesTheInstrumentFromBehindToo) {
  ScanPoints p = planeGrid();
  for (Eigen::Vector3f& x : p.xyz) x.x() = -10.f;  // the wall behind the instrument
  const TriangleMesh mesh = gridMesh(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_EQ(mesh.triangles.size(), 8u);
  expectFacingOrigin(mesh, Eigen::Vector3f::Zero());
}

TEST(LeicaConversion, GridMeshSplitsAtRangeJumps) {
  ScanPoints p = planeGrid();
  p.xyz[4] *= 2.f;  // the centre point (1, 1) lies twice as far along its ray
  const TriangleMesh mesh = gridMesh(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  // Six of the eight triangles touch the centre; the two that do not remain.
  const auto tris = gridTriangles(mesh);
  EXPECT_EQ(tris.size(), 2u);
  EXPECT_TRUE(tris.count(Tri{{1, 0}, {2, 0}, {2, 1}}));
  EXPECT_TRUE(tris.count(Tri{{0, 1}, {1, 2}, {0, 2}}));
  EXPECT_EQ(mesh.vertices.size(), 6u);  // only connected points are kept

  // A jump within the allowance (0.1 m + 5 % of 10 m) keeps every triangle.
  ScanPoints q = planeGrid();
  q.xyz[4] *= (10.f + 0.55f) / q.xyz[4].norm();
  EXPECT_EQ(gridMesh(q, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).triangles.size(), 8u);
  GridMeshConfig strict;
  strict.max_range_step = 0.5;
  strict.max_range_step_ratio = 0.0;
  EXPECT_EQ(gridMesh(q, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), strict).triangles.size(),
            2u);
}

TEST(LeicaConversion, GridMeshAroundHoles) {
  // Without the centre point each cell keeps the triangle of its other three.
  ScanPoints p = planeGrid();
  p.xyz[4] = Eigen::Vector3f::Zero();  // no return
  const auto tris = gridTriangles(gridMesh(p, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  EXPECT_EQ(tris, (std::set<Tri>{Tri{{0, 0}, {1, 0}, {0, 1}}, Tri{{1, 0}, {2, 0}, {2, 1}},
                                 Tri{{0, 1}, {1, 2}, {0, 2}}, Tri{{2, 1}, {2, 2}, {1, 2}}}));
  // Without the first corner (0, 0), cell (0, 0) keeps (1,0)-(1,1)-(0,1).
  ScanPoints q = planeGrid();
  q.xyz[0] = Eigen::Vector3f::Constant(NAN);
  const auto tq = gridTriangles(gridMesh(q, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  EXPECT_EQ(tq.size(), 7u);
  EXPECT_TRUE(tq.count(Tri{{1, 0}, {1, 1}, {0, 1}}));
}

TEST(LeicaConversion, GridMeshUsesTheFrameOffsetAndSparseGrids) {
  // Grid indices far apart (a sparse table) and a shifted frame.
  ScanPoints p;
  for (int v = 0; v < 2; ++v) {
    for (int h = 0; h < 2; ++h) {
      p.push_back(Eigen::Vector3f(10.f, 0.1f * h, 0.1f * v), 0, 0, uint16_t(60000 * h),
                  uint16_t(60000 * v));
      p.push_back(Eigen::Vector3f(10.f, 0.1f * h, 0.1f * v), 0, 0, uint16_t(60000 * h + 1),
                  uint16_t(60000 * v + 1));
    }
  }
  const Eigen::Vector3d setup(2600000, 1200000, 400);
  const TriangleMesh mesh = gridMesh(p, setup, setup - Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(mesh.triangles.size(), 0u);  // no two positions are neighbours
  ScanPoints q = planeGrid(2, 2);
  for (uint16_t& h : q.h_index) h = uint16_t(h + 65000);
  for (uint16_t& v : q.v_index) v = uint16_t(v + 65000);
  q.push_back(Eigen::Vector3f(5, 5, 5), 0, 0, 0, 0);  // forces a sparse table
  const TriangleMesh m = gridMesh(q, setup, setup - Eigen::Vector3d(1, 2, 3));
  ASSERT_EQ(m.triangles.size(), 2u);
  for (const Eigen::Vector3f& v : m.vertices.points) EXPECT_FLOAT_EQ(v.x(), 11.f);
}

TEST(LeicaConversion, AppendMesh) {
  TriangleMesh a = gridMesh(planeGrid(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  const TriangleMesh b =
      gridMesh(planeGrid(2, 2), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  appendMesh(&a, b);
  EXPECT_EQ(a.vertices.size(), 13u);
  EXPECT_EQ(a.triangles.size(), 10u);
  EXPECT_EQ(a.triangles.back().maxCoeff(), 12);
  a.validate();
}

TEST(LeicaConversion, LargeCloudsConvertExactlyAcrossThreads) {
  const size_t n = (size_t{3} << 19) + 5;
  ScanPoints p;
  p.resize(n, false);
  for (size_t i = 0; i < n; ++i) {
    p.xyz[i] = Eigen::Vector3f(float(i % 5000) * 0.01f, float(i / 5000) * 0.01f, 2.f);
    p.intensity[i] = uint16_t(i);
    p.snr[i] = uint16_t(i * 3);
    p.h_index[i] = uint16_t(i % 5000);
    p.v_index[i] = uint16_t(i / 5000);
  }
  const Eigen::Vector3d setup(2600000.0, 1200000.0, 400.0);
  const Eigen::Vector3d frame = setup - Eigen::Vector3d(1.0, 2.0, 3.0);
  const PointCloud cloud = toPointCloud(p, setup, frame);
  ASSERT_EQ(cloud.size(), n);
  cloud.validate();
  size_t wrong = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f expected =
        (p.xyz[i].cast<double>() + Eigen::Vector3d(1, 2, 3)).cast<float>();
    wrong += cloud.points[i] != expected || cloud.intensity[i] != float(p.intensity[i]) ||
             cloud.scalar("snr")->values[i] != float(p.snr[i]) ||
             cloud.scalar("v_index")->values[i] != float(p.v_index[i]);
  }
  EXPECT_EQ(wrong, 0u);
}
