#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "hull_modelling/common/trajectory.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::TempDir;

namespace {

test::CommandResult run(const std::string& args) {
  return test::runCommand(std::string(EVALUATE_TRAJECTORY_EXE) + " " + args);
}

// A 10 m x 5 m rectangle flown at 1 m/s, one pose per second.
common::Trajectory rectangle(const Eigen::Isometry3d& frame, const Eigen::Vector3d& error) {
  common::Trajectory t;
  const Eigen::Vector3d corners[] = {{0, 0, 0}, {10, 0, 0}, {10, 5, 0}, {0, 5, 0}, {0, 0, 0}};
  double stamp = 100.0;
  for (int leg = 0; leg < 4; ++leg) {
    const Eigen::Vector3d a = corners[leg], b = corners[leg + 1];
    const int steps = static_cast<int>((b - a).norm());
    for (int k = 0; k < steps; ++k) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = a + (b - a) * (double(k) / steps) + error;
      t.push_back(common::StampedPose::fromTransform(stamp, frame * pose));
      stamp += 1.0;
    }
  }
  return t;
}

TEST(EvaluateTrajectoryTool, HandComputedErrors) {
  TempDir dir;
  const common::Trajectory reference = rectangle(Eigen::Isometry3d::Identity(), {0, 0, 0});
  common::writeTum(dir.file("ref.tum"), reference);
  // The same path 0.3 m off along x: 0.3 m as given, 0 after alignment.
  common::writeTum(dir.file("offset.tum"), rectangle(Eigen::Isometry3d::Identity(), {0.3, 0, 0}));
  test::CommandResult r = run(dir.file("offset.tum") + " " + dir.file("ref.tum") + " --no-align");
  ASSERT_EQ(r.status, 0) << r.output;
  // The last pose is 1 m short of closing the rectangle: 29 m, 0.3 / 29 = 1.034 %.
  EXPECT_NE(r.output.find("path length         29.000 m"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ATE RMSE            0.3000 m (1.034 % of the distance)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("poses matched       30 of 30"), std::string::npos) << r.output;

  // In another frame (rotated 30 degrees, moved 50 m): the alignment finds it.
  Eigen::Isometry3d frame = Eigen::Isometry3d::Identity();
  frame.rotate(Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitZ()));
  frame.translation() = Eigen::Vector3d(50, -20, 3);
  common::writeTum(dir.file("moved.tum"), rectangle(frame, {0, 0, 0}));
  r = run(dir.file("moved.tum") + " " + dir.file("ref.tum") + " --json " + dir.file("ate.json") +
          " --aligned " + dir.file("aligned.tum"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("ATE RMSE            0.0000 m"), std::string::npos) << r.output;
  const std::string json = test::readText(dir.file("ate.json"));
  EXPECT_NE(json.find("\"matched\": 30"), std::string::npos) << json;
  EXPECT_NE(json.find("\"estimate_T_reference\""), std::string::npos) << json;
  const common::Trajectory aligned = common::readTum(dir.file("aligned.tum"));
  ASSERT_EQ(aligned.size(), reference.size());
  for (size_t i = 0; i < aligned.size(); ++i) {
    EXPECT_LT((aligned.poses()[i].translation - reference.poses()[i].translation).norm(), 1e-6);
  }
}

TEST(EvaluateTrajectoryTool, BadInputFailsWithAReason) {
  TempDir dir;
  common::writeTum(dir.file("ref.tum"), rectangle(Eigen::Isometry3d::Identity(), {0, 0, 0}));
  test::CommandResult r = run(dir.file("missing.tum") + " " + dir.file("ref.tum"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("missing.tum"), std::string::npos) << r.output;

  test::writeText(dir.file("bad.tum"), "100 1 2 3 0 0 0 1\n101 1 2 x 0 0 0 1\n");
  r = run(dir.file("bad.tum") + " " + dir.file("ref.tum"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("bad.tum"), std::string::npos) << r.output;

  test::writeText(dir.file("empty.tum"), "# nothing\n");
  r = run(dir.file("empty.tum") + " " + dir.file("ref.tum"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("no poses"), std::string::npos) << r.output;

  test::writeText(dir.file("later.tum"), "900 1 2 3 0 0 0 1\n901 1 2 3 0 0 0 1\n");
  r = run(dir.file("later.tum") + " " + dir.file("ref.tum"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("same clock"), std::string::npos) << r.output;

  r = run(dir.file("ref.tum"));
  EXPECT_EQ(r.status, 2);
}

}  // namespace
