// Runs the leica_export tool on exports made by the writer.

#include <sys/wait.h>

#include <cstdlib>

#include <gtest/gtest.h>

#include "hull_modelling/common/pcd_io.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/leica/export.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::TempDir;

namespace {

struct Result {
  int status;
  std::string out, err;
};

Result runTool(const TempDir& dir, const std::string& args) {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const std::string command = std::string("HULL_MODELLING_QUIET=1 '") + LEICA_EXPORT_EXE + "' " +
                              args + " >'" + out + "' 2>'" + err + "'";
  const int raw = std::system(command.c_str());
  return Result{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, test::readText(out), test::readText(err)};
}

// One setup 1000 km from the grid origin with a 4 x 3 grid scan in colour, and
// a second setup 10 m east with a colourless 2 x 2 scan.
std::string writeSample(const TempDir& dir) {
  leica::Export e;
  e.points.push_back({"CP1", {1000000.5, 2000000.25, 300.0}, 0.0, "reference"});
  for (int s = 0; s < 2; ++s) {
    leica::InstrumentSetup setup;
    setup.id = "s" + std::to_string(s);
    setup.station = Eigen::Vector3d(1000000.0 + 10 * s, 2000000.0, 300.0);
    leica::Scan scan;
    scan.name = s == 0 ? "wall" : "floor";
    scan.layout =
        s == 0 ? leica::SdbLayout::kHeader520Record23Rgb : leica::SdbLayout::kHeader504Record20;
    const int columns = s == 0 ? 4 : 2, rows = s == 0 ? 3 : 2;
    for (int v = 0; v < rows; ++v) {
      for (int h = 0; h < columns; ++h) {
        const std::optional<common::Rgb> c =
            s == 0 ? std::optional<common::Rgb>(common::Rgb{uint8_t(h), uint8_t(v), 7})
                   : std::nullopt;
        scan.points.push_back(Eigen::Vector3f(5.f, 0.1f * h, 0.1f * v), 100, 50, uint16_t(h),
                              uint16_t(v), c);
      }
    }
    setup.scans.push_back(scan);
    e.setups.push_back(setup);
  }
  const std::string xml = dir.file("export.xml");
  leica::writeExport(xml, e);
  return xml;
}

}  // namespace

TEST(LeicaExportTool, WritesCloudAndMesh) {
  TempDir dir;
  const std::string xml = writeSample(dir);
  const Result r = runTool(
      dir, "'" + xml + "' --out '" + dir.file("c.ply") + "' --mesh '" + dir.file("m.ply") + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("16 points of 2 scan(s)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1000000.0000 2000000.0000 300.0000"), std::string::npos) << r.out;
  const common::TriangleMesh cloud = common::readPly(dir.file("c.ply"));
  ASSERT_EQ(cloud.vertices.size(), 16u);
  EXPECT_EQ(cloud.vertices.points[0], Eigen::Vector3f(5.f, 0.f, 0.f));
  EXPECT_EQ(cloud.vertices.points[12], Eigen::Vector3f(15.f, 0.f, 0.f));  // second setup
  EXPECT_TRUE(cloud.vertices.colors.empty());  // the second scan has none
  ASSERT_NE(cloud.vertices.scalar("h_index"), nullptr);
  const common::TriangleMesh mesh = common::readPly(dir.file("m.ply"));
  EXPECT_EQ(mesh.triangles.size(), 3u * 2 * 2 + 2u);  // 6 + 1 cells of two triangles
  EXPECT_EQ(mesh.vertices.size(), 16u);
}

TEST(LeicaExportTool, WritesOneScanAsPcd) {
  TempDir dir;
  const std::string xml = writeSample(dir);
  const Result r = runTool(dir, "'" + xml + "' --scan wall --out '" + dir.file("wall.pcd") + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  const common::PointCloud cloud = common::readPcd(dir.file("wall.pcd"));
  ASSERT_EQ(cloud.size(), 12u);
  ASSERT_EQ(cloud.colors.size(), 12u);
  EXPECT_EQ(cloud.colors[5], (common::Rgb{1, 1, 7}));
  EXPECT_EQ(cloud.intensity[5], 100.f);
  EXPECT_EQ(cloud.scalar("snr")->values[5], 50.f);
}

TEST(LeicaExportTool, BadInputGivesOneLineAndNonZeroExit) {
  TempDir dir;
  const std::string xml = writeSample(dir);
  auto expectFailure = [&](const std::string& args, const std::string& reason) {
    const Result r = runTool(dir, args);
    EXPECT_NE(r.status, 0) << args;
    EXPECT_EQ(r.err.rfind("leica_export: ", 0), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(reason), std::string::npos) << r.err;
  };
  expectFailure("'" + dir.file("none.xml") + "' --out '" + dir.file("a.ply") + "'", "none.xml");
  expectFailure("'" + xml + "' --out '" + dir.file("a.xyz") + "'", "unknown cloud format");
  expectFailure("'" + xml + "' --scan keel --out '" + dir.file("a.ply") + "'", "no scan named");
  expectFailure("'" + xml + "'", "--out");
  ::unlink(dir.file("floor.sdb").c_str());
  expectFailure("'" + xml + "' --out '" + dir.file("a.ply") + "'", "floor.sdb");
  EXPECT_FALSE(test::fileExists(dir.file("a.ply")));
}
