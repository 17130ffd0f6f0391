// refine_mesh: output, printed report and errors, run as a separate process.

#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "hull_modelling/common/ply_io.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::TempDir;

namespace {

test::CommandResult run(const std::string& args) {
  return test::runCommand(std::string(REFINE_MESH_EXE) + " " + args);
}

size_t lineCount(const std::string& text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

/// A 2 m x 2 m grid at 5 cm with a 10 cm hole in the middle and a small detached
/// square 1 m above it (8 triangles), z noise of +-5 mm.
common::TriangleMesh testMesh() {
  common::TriangleMesh m;
  const int n = 41;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const float z = 0.005f * static_cast<float>(((i * 7 + j * 13) % 5) - 2) / 2.0f;
      m.vertices.push_back({i * 0.05f, j * 0.05f, z});
    }
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      if ((i == 19 || i == 20) && (j == 19 || j == 20)) continue;
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.triangles.emplace_back(a, b, d);
      m.triangles.emplace_back(a, d, c);
    }
  }
  const int base = static_cast<int>(m.vertices.size());
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) m.vertices.push_back({i * 0.05f, j * 0.05f, 1.0f});
  }
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      const int a = base + j * 3 + i, b = a + 1, c = a + 3, d = c + 1;
      m.triangles.emplace_back(a, b, d);
      m.triangles.emplace_back(a, d, c);
    }
  }
  return m;
}

}  // namespace

TEST(RefineMeshTool, RefinesAndReportsEveryStepAndKeepsTheInput) {
  TempDir dir;
  const std::string in = dir.file("raw.ply"), out = dir.file("refined.ply");
  const common::TriangleMesh mesh = testMesh();
  common::writePly(in, mesh);
  const std::string before = test::readText(in);

  const test::CommandResult r = run(in + " " + out + " --color-mode height --max-hole-perimeter 1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(test::readText(in), before);
  EXPECT_NE(r.output.find("components: 1 removed (8 triangles"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("holes: 1 filled"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1 left open (perimeters 8.0"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("smoothing: taubin, 10 iterations, vertices moved mean"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("colour: height"), std::string::npos) << r.output;

  const common::TriangleMesh refined = common::readPly(out);
  EXPECT_EQ(refined.vertices.colors.size(), refined.vertices.size());
  // The plane's triangles minus the detached part's, plus the hole's patch.
  EXPECT_GT(refined.triangles.size(), mesh.triangles.size() - 8);
  for (const auto& p : refined.vertices.points) EXPECT_LT(p.z(), 0.5f);
  // Smoothing reduced the +-5 mm ripple.
  double before_sq = 0.0, after_sq = 0.0;
  for (size_t i = 0; i < 41 * 41; ++i) before_sq += std::pow(mesh.vertices.points[i].z(), 2);
  for (const auto& p : refined.vertices.points) after_sq += std::pow(p.z(), 2);
  EXPECT_LT(std::sqrt(after_sq / refined.vertices.size()), 0.5 * std::sqrt(before_sq / (41 * 41)));
}

TEST(RefineMeshTool, StepsCanBeSwitchedOff) {
  TempDir dir;
  const std::string in = dir.file("raw.ply"), out = dir.file("same.ply");
  const common::TriangleMesh mesh = testMesh();
  common::writePly(in, mesh);
  const test::CommandResult r = run(in + " " + out +
                                    " --no-remove-small-components --no-fill-holes --smoothing none"
                                    " --color-mode uniform --uniform-color 1,2,3");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("components: off"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("holes: off"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("smoothing: off"), std::string::npos) << r.output;
  // Only the vertex in the middle of the hole, used by no triangle, is gone.
  const common::TriangleMesh same = common::readPly(out);
  ASSERT_EQ(same.triangles.size(), mesh.triangles.size());
  ASSERT_EQ(same.vertices.size(), mesh.vertices.size() - 1);
  const size_t unused = 20 * 41 + 20;
  for (size_t i = 0; i < same.vertices.size(); ++i) {
    EXPECT_EQ(same.vertices.points[i], mesh.vertices.points[i < unused ? i : i + 1]);
    EXPECT_EQ(same.vertices.colors[i], (common::Rgb{1, 2, 3}));
  }
}

TEST(RefineMeshTool, ColoursByDistanceToAReference) {
  TempDir dir;
  const std::string in = dir.file("raw.ply"), out = dir.file("d.ply"), ref = dir.file("ref.ply");
  common::writePly(in, testMesh());
  common::TriangleMesh plane;
  for (float y : {-5.0f, 5.0f}) {
    for (float x : {-5.0f, 5.0f}) plane.vertices.push_back({x, y, 0.0f});
  }
  plane.triangles = {{0, 1, 3}, {0, 3, 2}};
  common::writePly(ref, plane);
  const test::CommandResult missing = run(in + " " + out + " --color-mode distance");
  EXPECT_NE(missing.status, 0);
  EXPECT_NE(missing.output.find("--reference"), std::string::npos) << missing.output;
  const test::CommandResult r =
      run(in + " " + out + " --color-mode distance --reference " + ref + " --color-map turbo");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("colour: distance over [0"), std::string::npos) << r.output;
  EXPECT_EQ(common::readPly(out).vertices.colors.size(), common::readPly(out).vertices.size());
}

TEST(RefineMeshTool, BadInputGivesAOneLineErrorAndANonZeroExit) {
  TempDir dir;
  const std::string good = dir.file("good.ply");
  common::writePly(good, testMesh());

  const test::CommandResult missing = run(dir.file("none.ply") + " " + dir.file("out.ply"));
  EXPECT_NE(missing.status, 0);
  EXPECT_EQ(lineCount(missing.output), 1u) << missing.output;
  EXPECT_NE(missing.output.find("none.ply"), std::string::npos) << missing.output;

  const std::string bad = dir.file("bad.ply");
  test::writeText(bad,
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n");
  const test::CommandResult malformed = run(bad + " " + dir.file("out.ply"));
  EXPECT_NE(malformed.status, 0);
  EXPECT_EQ(lineCount(malformed.output), 1u) << malformed.output;
  EXPECT_NE(malformed.output.find("bad.ply"), std::string::npos) << malformed.output;

  const std::string cloud = dir.file("cloud.ply");
  common::PointCloud points;
  points.push_back({0, 0, 0});
  points.push_back({1, 0, 0});
  common::writePly(cloud, points);
  const test::CommandResult no_faces = run(cloud + " " + dir.file("out.ply"));
  EXPECT_NE(no_faces.status, 0);
  EXPECT_NE(no_faces.output.find("no faces"), std::string::npos) << no_faces.output;

  const std::string before = test::readText(good);
  const test::CommandResult same = run(good + " " + good);
  EXPECT_NE(same.status, 0);
  EXPECT_NE(same.output.find("input"), std::string::npos) << same.output;
  const test::CommandResult same2 = run(good + " " + dir.path() + "/./good.ply");
  EXPECT_NE(same2.status, 0);
  EXPECT_EQ(test::readText(good), before);

  const test::CommandResult option = run(good + " " + dir.file("o.ply") + " --smoothing laplace");
  EXPECT_NE(option.status, 0);
  EXPECT_EQ(lineCount(option.output), 1u) << option.output;
  EXPECT_NE(option.output.find("laplace"), std::string::npos) << option.output;
  const test::CommandResult mu = run(good + " " + dir.file("o.ply") + " --taubin-mu -0.2");
  EXPECT_NE(mu.status, 0);
  EXPECT_NE(mu.output.find("taubin_mu"), std::string::npos) << mu.output;
  // Nothing was written by the failed runs.
  EXPECT_FALSE(test::fileExists(dir.file("out.ply")));
  EXPECT_FALSE(test::fileExists(dir.file("o.ply")));
}
