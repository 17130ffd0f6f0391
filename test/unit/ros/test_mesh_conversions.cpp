#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/ros/mesh_conversions.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"

using hull_modelling::common::FormatError;
using hull_modelling::common::Rgb;
using hull_modelling::common::TriangleMesh;
using hull_modelling::tsdf::BlockMesh;
using namespace hull_modelling::conversions;

namespace {

// The unit square in z = 2 as two triangles sharing the diagonal 0-2.
BlockMesh square() {
  BlockMesh m;
  m.vertices = {{0, 0, 2}, {1, 0, 2}, {1, 1, 2}, {0, 1, 2}};
  m.normals.assign(4, Eigen::Vector3f::UnitZ());
  m.colours = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {51, 102, 153}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

void expectPoint(const geometry_msgs::Point& p, const Eigen::Vector3f& v) {
  EXPECT_DOUBLE_EQ(p.x, v.x());
  EXPECT_DOUBLE_EQ(p.y, v.y());
  EXPECT_DOUBLE_EQ(p.z, v.z());
}

}  // namespace

TEST(MeshConversions, BlockMeshBecomesATriangleListWithOneColourPerCorner) {
  const BlockMesh mesh = square();
  visualization_msgs::Marker m;
  m.header.frame_id = "hull";
  m.id = 7;
  toMarker(mesh, colourRgba(0.5f, 0.5f, 0.5f, 0.75f), &m);
  EXPECT_EQ(m.type, visualization_msgs::Marker::TRIANGLE_LIST);
  EXPECT_EQ(m.action, visualization_msgs::Marker::ADD);
  EXPECT_EQ(m.header.frame_id, "hull");  // left alone
  EXPECT_EQ(m.id, 7);
  EXPECT_DOUBLE_EQ(m.pose.orientation.w, 1.0);
  EXPECT_DOUBLE_EQ(m.scale.x, 1.0);
  ASSERT_EQ(m.points.size(), 6u);
  ASSERT_EQ(m.colors.size(), 6u);
  const int corners[6] = {0, 1, 2, 0, 2, 3};
  for (int i = 0; i < 6; ++i) {
    expectPoint(m.points[i], mesh.vertices[corners[i]]);
    EXPECT_FLOAT_EQ(m.colors[i].a, 0.75f) << i;
  }
  // Vertex 3 is (51, 102, 153) / 255 = (0.2, 0.4, 0.6); vertex 1 pure green.
  EXPECT_FLOAT_EQ(m.colors[5].r, 0.2f);
  EXPECT_FLOAT_EQ(m.colors[5].g, 0.4f);
  EXPECT_FLOAT_EQ(m.colors[5].b, 0.6f);
  EXPECT_FLOAT_EQ(m.colors[1].r, 0.0f);
  EXPECT_FLOAT_EQ(m.colors[1].g, 1.0f);
  EXPECT_FLOAT_EQ(m.colors[1].b, 0.0f);
}

TEST(MeshConversions, WithoutVertexColoursTheMarkerColourIsUsed) {
  BlockMesh mesh = square();
  mesh.colours.clear();
  visualization_msgs::Marker m;
  toMarker(mesh, colourRgba(0.1f, 0.2f, 0.3f), &m);
  EXPECT_EQ(m.points.size(), 6u);
  EXPECT_TRUE(m.colors.empty());
  EXPECT_FLOAT_EQ(m.color.r, 0.1f);
  EXPECT_FLOAT_EQ(m.color.g, 0.2f);
  EXPECT_FLOAT_EQ(m.color.b, 0.3f);
  EXPECT_FLOAT_EQ(m.color.a, 1.0f);
  // Reusing a marker replaces its content.
  toMarker(square(), colourRgba(0.1f, 0.2f, 0.3f), &m);
  EXPECT_EQ(m.points.size(), 6u);
  EXPECT_EQ(m.colors.size(), 6u);
}

TEST(MeshConversions, TriangleMeshBecomesAMarkerAndAShapeMesh) {
  const BlockMesh block = square();
  TriangleMesh mesh;
  mesh.vertices.points = block.vertices;
  mesh.vertices.width = 4;
  mesh.vertices.colors = block.colours;
  mesh.triangles = block.triangles;
  visualization_msgs::Marker m;
  toMarker(mesh, colourRgba(1, 1, 1), &m);
  ASSERT_EQ(m.points.size(), 6u);
  expectPoint(m.points[4], block.vertices[2]);
  EXPECT_FLOAT_EQ(m.colors[4].b, 1.0f);

  const shape_msgs::Mesh s = toShapeMsg(mesh);
  ASSERT_EQ(s.vertices.size(), 4u);
  ASSERT_EQ(s.triangles.size(), 2u);
  for (int i = 0; i < 4; ++i) expectPoint(s.vertices[i], block.vertices[i]);
  EXPECT_EQ(s.triangles[1].vertex_indices[0], 0u);
  EXPECT_EQ(s.triangles[1].vertex_indices[1], 2u);
  EXPECT_EQ(s.triangles[1].vertex_indices[2], 3u);
  const shape_msgs::Mesh from_block = toShapeMsg(block);
  EXPECT_EQ(from_block.vertices.size(), 4u);
  EXPECT_EQ(from_block.triangles.size(), 2u);
}

TEST(MeshConversions, EmptyMeshGivesAnEmptyMarker) {
  visualization_msgs::Marker m;
  toMarker(BlockMesh(), colourRgba(1, 1, 1), &m);
  EXPECT_EQ(m.type, visualization_msgs::Marker::TRIANGLE_LIST);
  EXPECT_TRUE(m.points.empty());
  EXPECT_TRUE(toShapeMsg(TriangleMesh()).triangles.empty());
}

TEST(MeshConversions, BadIndicesAndColourCountsAreRejected) {
  visualization_msgs::Marker m;
  BlockMesh bad = square();
  bad.triangles.push_back({0, 2, 4});
  EXPECT_THROW(toMarker(bad, colourRgba(1, 1, 1), &m), FormatError);
  EXPECT_THROW(toShapeMsg(bad), FormatError);
  bad = square();
  bad.triangles.push_back({-1, 0, 1});
  EXPECT_THROW(toShapeMsg(bad), FormatError);
  bad = square();
  bad.colours.pop_back();
  try {
    toMarker(bad, colourRgba(1, 1, 1), &m);
    FAIL() << "no exception";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("3 colours for 4 vertices"), std::string::npos)
        << e.what();
  }
}

TEST(MeshConversions, MeshOfAPlaneInTheTsdfLiesOnThePlane) {
  // Distances of the plane z = 0.37 in a layer of 0.1 m voxels, one block.
  hull_modelling::tsdf::TsdfLayer layer(0.1f, 8);
  hull_modelling::tsdf::Block& b = layer.allocateBlock({0, 0, 0});
  for (int z = 0; z < 8; ++z) {
    for (int y = 0; y < 8; ++y) {
      for (int x = 0; x < 8; ++x) {
        hull_modelling::tsdf::TsdfVoxel& v = b.voxel({x, y, z});
        v.distance = (z + 0.5f) * 0.1f - 0.37f;
        v.weight = 1.0f;
      }
    }
  }
  hull_modelling::tsdf::MesherConfig config;
  config.colour_mode = hull_modelling::tsdf::MeshColourMode::kNone;
  BlockMesh mesh;
  hull_modelling::tsdf::meshBlock(layer, {0, 0, 0}, config, &mesh);
  ASSERT_FALSE(mesh.empty());
  visualization_msgs::Marker m;
  toMarker(mesh, colourRgba(1, 1, 1), &m);
  ASSERT_EQ(m.points.size(), 3 * mesh.triangles.size());
  for (const geometry_msgs::Point& p : m.points) EXPECT_NEAR(p.z, 0.37, 1e-5);
  EXPECT_TRUE(m.colors.empty());
}

TEST(MeshConversions, ShapeMeshBecomesATriangleMeshAndBadOnesAreRefused) {
  TriangleMesh mesh;
  mesh.vertices.points = {{0, 0, 2}, {1, 0, 2}, {1, 1, 2}, {0, 1, 2}};
  mesh.vertices.width = 4;
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  const TriangleMesh back = fromShapeMsg(toShapeMsg(mesh));
  ASSERT_EQ(back.vertices.points.size(), 4u);
  ASSERT_EQ(back.triangles.size(), 2u);
  EXPECT_EQ(back.triangles[1], Eigen::Vector3i(0, 2, 3));
  EXPECT_TRUE(back.vertices.points[2].isApprox(Eigen::Vector3f(1, 1, 2)));
  shape_msgs::Mesh bad = toShapeMsg(mesh);
  bad.triangles[1].vertex_indices[2] = 4;
  EXPECT_THROW(fromShapeMsg(bad), FormatError);
  bad = toShapeMsg(mesh);
  bad.vertices[0].x = std::nan("");
  EXPECT_THROW(fromShapeMsg(bad), FormatError);
}
