#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "hull_modelling/common/cloud_io.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"
#include "test_support.h"

using namespace hull_modelling::common;
using hull_modelling::test::readText;
using hull_modelling::test::TempDir;
using hull_modelling::test::writeText;

namespace {

TriangleMesh makeMesh() {
  TriangleMesh mesh;
  PointCloud& v = mesh.vertices;
  v.push_back({0.f, 0.f, 0.f});  // a vertex at the origin is a real vertex
  v.push_back({1.5f, -2.25f, 3.125f});
  v.push_back({-4.f, 5.f, 1e-3f});
  v.push_back({7.f, 8.f, 9.f});
  v.normals = {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}, {0.6f, 0.8f, 0}};
  v.colors = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {12, 34, 56}};
  v.intensity = {0.f, 10.5f, 100.f, 1e6f};
  v.addScalar("distance").values = {0.01f, -0.02f, 0.5f, 3.f};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

void expectSameMesh(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) {
    EXPECT_EQ(a.vertices.points[i], b.vertices.points[i]) << i;
    EXPECT_EQ(a.vertices.normals[i], b.vertices.normals[i]) << i;
    EXPECT_EQ(a.vertices.colors[i], b.vertices.colors[i]) << i;
    EXPECT_EQ(a.vertices.intensity[i], b.vertices.intensity[i]) << i;
  }
  ASSERT_NE(b.vertices.scalar("distance"), nullptr);
  EXPECT_EQ(a.vertices.scalar("distance")->values, b.vertices.scalar("distance")->values);
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (size_t i = 0; i < a.triangles.size(); ++i) EXPECT_EQ(a.triangles[i], b.triangles[i]);
}

}  // namespace

TEST(PlyIo, BinaryRoundTripKeepsEveryAttribute) {
  TempDir dir;
  const TriangleMesh mesh = makeMesh();
  writePly(dir.file("m.ply"), mesh);
  const std::string text = readText(dir.file("m.ply"));
  EXPECT_NE(text.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(text.find("property list uchar int vertex_indices"), std::string::npos);
  expectSameMesh(mesh, readPly(dir.file("m.ply")));
}

TEST(PlyIo, AsciiRoundTripKeepsEveryAttribute) {
  TempDir dir;
  const TriangleMesh mesh = makeMesh();
  writePly(dir.file("m.ply"), mesh, PlyFormat::kAscii);
  EXPECT_NE(readText(dir.file("m.ply")).find("format ascii 1.0"), std::string::npos);
  expectSameMesh(mesh, readPly(dir.file("m.ply")));
}

TEST(PlyIo, LidarAttributesRoundTrip) {
  TempDir dir;
  PointCloud c;
  c.push_back({1, 2, 3});
  c.push_back({4, 5, 6});
  c.time = {0.0, 0.099987654};
  c.ring = {0, 63};
  c.reflectivity = {7, 255};
  c.ambient = {1, 577};
  c.range_mm = {3742, 8775};
  writePly(dir.file("c.ply"), c);
  const PointCloud r = readCloud(dir.file("c.ply"));
  EXPECT_EQ(r.time, c.time);
  EXPECT_EQ(r.ring, c.ring);
  EXPECT_EQ(r.reflectivity, c.reflectivity);
  EXPECT_EQ(r.ambient, c.ambient);
  EXPECT_EQ(r.range_mm, c.range_mm);
}

TEST(PlyIo, ReadsHandWrittenAsciiWithQuadsDoublesAndOtherElements) {
  TempDir dir;
  writeText(dir.file("q.ply"),
            "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\n"
            "element vertex 4\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\n"
            "property uchar alpha\r\n"
            "element face 1\r\nproperty uchar flags\r\nproperty list uchar uint vertex_index\r\n"
            "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
            "end_header\r\n"
            "0 0 0 1\r\n1 0 0 2\r\n1 1 0 3\r\n0 1 0.5 4\r\n"
            "7 4 0 1 2 3\r\n"
            "0 2\r\n");
  const TriangleMesh m = readPly(dir.file("q.ply"));
  ASSERT_EQ(m.vertices.size(), 4u);
  EXPECT_EQ(m.vertices.points[3], Eigen::Vector3f(0, 1, 0.5f));
  ASSERT_NE(m.vertices.scalar("alpha"), nullptr);
  EXPECT_EQ(m.vertices.scalar("alpha")->values[2], 3.f);
  // A quad is split into a fan of two triangles.
  ASSERT_EQ(m.triangles.size(), 2u);
  EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 2, 3));
}

TEST(PlyIo, ReadsBigEndianBinary) {
  TempDir dir;
  std::string body =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 0\nproperty list uchar int vertex_indices\nend_header\n";
  const float xyz[3] = {1.5f, -2.f, 1024.f};
  for (float f : xyz) {
    uint8_t b[4];
    std::memcpy(b, &f, 4);
    for (int k = 3; k >= 0; --k) body.push_back(static_cast<char>(b[k]));
  }
  writeText(dir.file("be.ply"), body);
  const TriangleMesh m = readPly(dir.file("be.ply"));
  ASSERT_EQ(m.vertices.size(), 1u);
  EXPECT_EQ(m.vertices.points[0], Eigen::Vector3f(1.5f, -2.f, 1024.f));
}

TEST(PlyIo, CloudWithoutFacesHasNoFaceElement) {
  TempDir dir;
  PointCloud c;
  c.push_back({1, 2, 3});
  writePly(dir.file("c.ply"), c, PlyFormat::kAscii);
  EXPECT_EQ(readText(dir.file("c.ply")).find("element face"), std::string::npos);
  EXPECT_EQ(readPly(dir.file("c.ply")).triangles.size(), 0u);
}

namespace {

std::string errorOf(const std::string& path) {
  try {
    readPly(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(PlyIo, MalformedFilesGiveClearErrors) {
  TempDir dir;
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  // Truncated vertex data: 3 vertices need 36 bytes.
  writeText(dir.file("trunc.ply"), header + std::string(20, '\0'));
  EXPECT_NE(errorOf(dir.file("trunc.ply")).find("truncated"), std::string::npos);
  // Vertices complete, face cut off.
  writeText(dir.file("trunc_face.ply"), header + std::string(36, '\0') + "\x03");
  EXPECT_NE(errorOf(dir.file("trunc_face.ply")).find("truncated"), std::string::npos);
  // Face index out of range.
  std::string bad_index = header + std::string(36, '\0');
  bad_index += '\x03';
  const int idx[3] = {0, 1, 7};
  bad_index.append(reinterpret_cast<const char*>(idx), 12);
  writeText(dir.file("index.ply"), bad_index);
  EXPECT_NE(errorOf(dir.file("index.ply")).find("vertex 7 of 3"), std::string::npos);

  writeText(dir.file("magic.ply"), "plx\n");
  EXPECT_NE(errorOf(dir.file("magic.ply")).find("not a PLY"), std::string::npos);
  writeText(dir.file("noend.ply"), "ply\nformat ascii 1.0\nelement vertex 1\n");
  EXPECT_NE(errorOf(dir.file("noend.ply")).find("end_header"), std::string::npos);
  writeText(dir.file("type.ply"),
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\nend_header\n");
  EXPECT_NE(errorOf(dir.file("type.ply")).find("unknown property type 'flaot'"), std::string::npos);
  writeText(dir.file("number.ply"),
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n1 2 abc\n");
  EXPECT_NE(errorOf(dir.file("number.ply")).find("'abc' is not a number"), std::string::npos);
  writeText(dir.file("short.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n1 2 3\n");
  EXPECT_NE(errorOf(dir.file("short.ply")).find("file ends"), std::string::npos);
  writeText(dir.file("noxyz.ply"),
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n");
  EXPECT_NE(errorOf(dir.file("noxyz.ply")).find("no 'y' field"), std::string::npos);
  writeText(dir.file("novert.ply"), "ply\nformat ascii 1.0\nend_header\n");
  EXPECT_NE(errorOf(dir.file("novert.ply")).find("no vertex element"), std::string::npos);
  EXPECT_THROW(readPly(dir.file("missing.ply")), IoError);
  EXPECT_NE(errorOf(dir.file("missing.ply")).find("missing.ply: cannot open"), std::string::npos);
}

TEST(PlyIo, WriteRejectsBadTrianglesAndKeepsTheOldFile) {
  TempDir dir;
  writePly(dir.file("m.ply"), makeMesh());
  const std::string before = readText(dir.file("m.ply"));
  TriangleMesh bad = makeMesh();
  bad.triangles.push_back({0, 1, 4});
  EXPECT_THROW(writePly(dir.file("m.ply"), bad), FormatError);
  EXPECT_EQ(readText(dir.file("m.ply")), before);
  EXPECT_EQ(dir.list().size(), 1u);  // no temporary file left behind
}

TEST(PlyIo, ReadCloudChoosesTheReaderByExtension) {
  TempDir dir;
  writePly(dir.file("a.PLY"), makeMesh());
  EXPECT_EQ(readCloud(dir.file("a.PLY")).size(), 4u);
  EXPECT_THROW(readCloud(dir.file("a.xyz")), FormatError);
  EXPECT_EQ(fileExtension("/x.y/z"), "");
  EXPECT_EQ(fileExtension("a/b.Pcd"), ".pcd");
}

TEST(FilePath, ParentFolder) {
  EXPECT_EQ(parentFolder("a/b/c.ply"), "a/b");
  EXPECT_EQ(parentFolder("c.ply"), ".");
  EXPECT_EQ(parentFolder("/c.ply"), "/");
}
