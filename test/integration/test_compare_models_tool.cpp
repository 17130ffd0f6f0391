// compare_models: a simulated hull against samples of itself (PLY, PCD) and
// against a simulated Leica export, its JSON and distance outputs, and errors,
// run as a separate process.

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "hull_modelling/common/pcd_io.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/leica/export.h"
#include "hull_modelling/mesh/align.h"
#include "hull_modelling/sim/leica_survey.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::TempDir;

namespace {

test::CommandResult run(const std::string& args) {
  return test::runCommand("HULL_MODELLING_QUIET=1 " + std::string(COMPARE_MODELS_EXE) + " " + args);
}

/// Runs the tool and keeps only what it writes on stderr.
test::CommandResult runForErrors(const std::string& args) {
  return test::runCommand("(HULL_MODELLING_QUIET=1 " + std::string(COMPARE_MODELS_EXE) + " " +
                          args + " 2>&1 >/dev/null)");
}

/// The three numbers after `"key": [` following `"object"` in a JSON text.
Eigen::Vector3d jsonVector(const std::string& json, const std::string& object,
                           const std::string& key) {
  size_t at = json.find("\"" + object + "\"");
  if (at == std::string::npos) return Eigen::Vector3d::Constant(NAN);
  at = json.find("\"" + key + "\": [", at);
  if (at == std::string::npos) return Eigen::Vector3d::Constant(NAN);
  const char* p = json.c_str() + json.find('[', at) + 1;
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    v[i] = std::strtod(p, &end);
    p = end + 1;  // skip the comma
  }
  return v;
}

/// The number after `"key": ` following `"object"` in a JSON text.
double jsonNumber(const std::string& json, const std::string& object, const std::string& key) {
  const size_t at = json.find("\"" + object + "\"");
  return at == std::string::npos ? NAN : test::jsonNumber(json, key, at);
}

size_t lineCount(const std::string& text) {
  size_t n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

class CompareModelsTool : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    world_ = new sim::World(sim::makeHullWorld());
    common::writePly(dir_->file("model.ply"), world_->structure.mesh);
    // The reference: surface samples 1 cm off the model in a frame moved by a
    // known offset.
    common::PointCloud s = sim::sampleSurface(world_->structure, 0.3, 9);
    s.normals.clear();
    truth_ = Eigen::Isometry3d::Identity();
    truth_.linear() = mesh::fromRollPitchYaw(0.01, 0.0, -0.02);
    truth_.translation() = Eigen::Vector3d(0.5, -0.3, 0.2);
    const Eigen::Isometry3d inverse = truth_.inverse();
    std::mt19937 rng(2);
    std::normal_distribution<double> g(0.0, 0.002);
    for (auto& p : s.points) {
      p = (inverse * (p.cast<double>() + Eigen::Vector3d(g(rng), g(rng), g(rng)))).cast<float>();
    }
    common::writePly(dir_->file("reference.ply"), s);
    common::writePcd(dir_->file("reference.pcd"), s);
  }
  static void TearDownTestSuite() {
    delete world_;
    delete dir_;
  }
  static std::string file(const std::string& name) { return dir_->file(name); }

  static TempDir* dir_;
  static sim::World* world_;
  static Eigen::Isometry3d truth_;
};

TempDir* CompareModelsTool::dir_ = nullptr;
sim::World* CompareModelsTool::world_ = nullptr;
Eigen::Isometry3d CompareModelsTool::truth_;

}  // namespace

TEST_F(CompareModelsTool, AlignsAPlyCloudAndWritesJsonAndDistances) {
  const test::CommandResult r =
      run("--model " + file("model.ply") + " --reference " + file("reference.ply") +
          " --thresholds 0.01,0.05,1 --json " + file("out.json") + " --write-distances " +
          file("distances.ply") + " --threads 2");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("Threshold (m) | Average Distance (m) | Standard Deviation (m)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("roll pitch yaw (deg)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("histogram of the distances"), std::string::npos) << r.output;

  const std::string json = test::readText(file("out.json"));
  const Eigen::Vector3d t = jsonVector(json, "model_T_reference", "translation");
  EXPECT_LT((t - truth_.translation()).norm(), 0.005) << t.transpose() << "\n" << json;
  const Eigen::Vector3d rpy = jsonVector(json, "model_T_reference", "roll_pitch_yaw_deg");
  EXPECT_NEAR(rpy.x(), 0.01 * 180.0 / M_PI, 0.01) << json;
  EXPECT_NEAR(rpy.z(), -0.02 * 180.0 / M_PI, 0.01) << json;
  // 2 mm isotropic noise: the mean distance to the surface is 2 mm * sqrt(2 / pi).
  const double mean = jsonNumber(json, "all", "mean");
  EXPECT_NEAR(mean, 0.002 * std::sqrt(2.0 / M_PI), 0.0005) << json;
  EXPECT_NE(json.find("\"threshold\": 0.05"), std::string::npos) << json;

  const common::PointCloud d = common::readPly(file("distances.ply")).vertices;
  const common::ScalarField* f = d.scalar("distance");
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->values.size(), d.size());
  EXPECT_EQ(static_cast<double>(d.size()), jsonNumber(json, "statistics", "points"));
  double sum = 0.0;
  for (float v : f->values) sum += v;
  EXPECT_NEAR(sum / d.size(), mean, 1e-5);
}

TEST_F(CompareModelsTool, ReadsAPcdReferenceAndCrops) {
  const test::CommandResult r =
      run("--model " + file("model.ply") + " --reference " + file("reference.pcd") +
          " --crop -10,-20,-10,10,20,10 --json " + file("crop.json"));
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string json = test::readText(file("crop.json"));
  const Eigen::Vector3d lo = jsonVector(json, "region", "min");
  const Eigen::Vector3d hi = jsonVector(json, "region", "max");
  EXPECT_GE(lo.x(), -10.0);
  EXPECT_LE(hi.x(), 10.0);
  EXPECT_LT(test::jsonNumber(json, "compared_points"), test::jsonNumber(json, "reference_points"));
  const Eigen::Vector3d t = jsonVector(json, "model_T_reference", "translation");
  EXPECT_LT((t - truth_.translation()).norm(), 0.01) << t.transpose();
}

TEST_F(CompareModelsTool, ComparesALeicaExportInTheModelsFrame) {
  // A coarse survey of the hull from the far quay, in grid coordinates.
  sim::RayCaster caster(*world_);
  sim::LeicaSurveyConfig lc;
  lc.angular_step = 0.004;
  leica::writeExport(file("leica/survey.xml"), sim::simulateLeicaSurvey(caster, lc, 4));
  // The model frame's origin in grid coordinates (as extrinsics.json gives it).
  const Eigen::Vector3d origin = lc.grid_origin + world_->earth_T_hull.translation();
  char origin_arg[128];
  std::snprintf(origin_arg, sizeof(origin_arg), "%.9f,%.9f,%.9f", origin.x(), origin.y(),
                origin.z());

  const test::CommandResult exact =
      run("--model " + file("model.ply") + " --reference " + file("leica/survey.xml") +
          " --reference-origin " + origin_arg + " --no-align --json " + file("leica_exact.json"));
  ASSERT_EQ(exact.status, 0) << exact.output;
  const std::string e = test::readText(file("leica_exact.json"));
  // 2 mm range noise only.
  EXPECT_LT(jsonNumber(e, "all", "mean"), 0.003) << e;
  EXPECT_GT(jsonNumber(e, "statistics", "points"), 1000.0) << e;
  const Eigen::Vector3d file_t = jsonVector(e, "model_T_reference_file", "translation");
  // The JSON keeps 10 significant digits: 0.1 mm at grid coordinates.
  EXPECT_LT((file_t + origin).norm(), 1e-3) << file_t.transpose();

  // From the default origin (the first setup's), the coarse step finds the rest.
  const test::CommandResult coarse =
      run("--model " + file("model.ply") + " --reference " + file("leica/survey.xml") + " --json " +
          file("leica_coarse.json"));
  ASSERT_EQ(coarse.status, 0) << coarse.output;
  EXPECT_NE(coarse.output.find("coarse step used"), std::string::npos) << coarse.output;
  const std::string c = test::readText(file("leica_coarse.json"));
  leica::ReadOptions ro;
  ro.load_points = false;
  const Eigen::Vector3d default_origin =
      leica::readExport(file("leica/survey.xml"), ro).defaultOrigin();
  const Eigen::Vector3d t = jsonVector(c, "model_T_reference", "translation");
  EXPECT_LT((t - (default_origin - origin)).norm(), 0.02)
      << t.transpose() << " vs " << (default_origin - origin).transpose();
  EXPECT_LT(jsonNumber(c, "all", "mean"), 0.003) << c;
}

TEST_F(CompareModelsTool, BadInputExitsNonZeroWithOneLine) {
  common::writePly(file("empty.ply"), common::PointCloud());
  common::PointCloud cloud_only;
  cloud_only.push_back(Eigen::Vector3f(1.f, 2.f, 3.f));
  common::writePly(file("cloud_only.ply"), cloud_only);
  test::writeText(file("malformed.ply"),
                  "ply\nformat ascii 1.0\nelement vertex 3\nproperty "
                  "float x\nend_header\n1\n2\n");
  test::writeText(file("garbage.ply"), "this is not a ply file\n");
  test::writeText(file("bad.txt"), "1 2 3\n");
  const std::string model = " --model " + file("model.ply");
  const std::string ref = " --reference " + file("reference.ply");
  struct Case {
    std::string args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {model + " --reference " + file("missing.ply"), "missing.ply"},
      {" --model " + file("missing_model.ply") + ref, "missing_model.ply"},
      {model + " --reference " + file("empty.ply"), "the cloud has no points"},
      {" --model " + file("cloud_only.ply") + ref, "the mesh has no faces"},
      {" --model " + file("malformed.ply") + ref, "malformed.ply"},
      {model + " --reference " + file("garbage.ply"), "garbage.ply"},
      {model + " --reference " + file("bad.txt"), "unknown reference format"},
      {model + ref + " --crop 1,2,3,4,5", "--crop: expected 6 numbers"},
      {model + ref + " --crop 0,0,0,-1,1,1", "--crop: each minimum must be below its maximum"},
      {model + ref + " --thresholds 0.5,abc", "'abc' is not a finite number"},
      {model + ref + " --thresholds 0.5,-1", "--thresholds: every threshold must be positive"},
      {model + ref + " --crop 500,500,500,501,501,501", "crop box"},
      {model + ref + " --write-distances " + file("d.txt"), "must be a .ply file"},
      {model + ref + " --initial-transform 1,2", "--initial-transform"},
      {model + ref + " --kernel l1", "unknown robust kernel"},
      {model, "--reference is required"},
  };
  for (const Case& c : cases) {
    const test::CommandResult r = runForErrors(c.args);
    EXPECT_NE(r.status, 0) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(lineCount(r.output), 1u) << c.args << "\n" << r.output;
  }
}
