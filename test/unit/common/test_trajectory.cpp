#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/common/trajectory_eval.h"
#include "test_support.h"

using namespace hull_modelling::common;
using hull_modelling::test::readText;
using hull_modelling::test::TempDir;
using hull_modelling::test::writeText;

namespace {

StampedPose pose(double t, double x, double yaw) {
  StampedPose p;
  p.stamp = t;
  p.translation = Eigen::Vector3d(x, 2 * x, -x);
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  return p;
}

}  // namespace

TEST(Trajectory, TumRoundTrip) {
  TempDir dir;
  Trajectory t({pose(1700000000.123456789, 0.5, 0.1), pose(1700000000.25, 1.0, -2.0)});
  writeTum(dir.file("t.tum"), t);
  const Trajectory r = readTum(dir.file("t.tum"));
  ASSERT_EQ(r.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(r.poses()[i].stamp, t.poses()[i].stamp, 1e-6);  // double precision at 1.7e9 s
    EXPECT_TRUE(r.poses()[i].translation.isApprox(t.poses()[i].translation, 1e-8));
    EXPECT_NEAR(r.poses()[i].rotation.angularDistance(t.poses()[i].rotation), 0.0, 1e-7);
  }
  // "t x y z qx qy qz qw": the second pose has yaw -2, so qz = sin(-1), qw = cos(-1).
  const std::string text = readText(dir.file("t.tum"));
  EXPECT_NE(text.find("1700000000.250000000 1 2 -1 0 0 -0.841470985 0.540302306"),
            std::string::npos)
      << text;
}

TEST(Trajectory, ReadsCommentsAndBlankLines) {
  TempDir dir;
  writeText(dir.file("t.tum"), "# header\n\n  \n0.5 1 2 3 0 0 0 1\r\n# mid\n1.0 1 2 3 0 0 1 0\n");
  const Trajectory r = readTum(dir.file("t.tum"));
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r.poses()[1].rotation.z(), 1.0);
}

TEST(Trajectory, MalformedFilesNameTheLine) {
  TempDir dir;
  auto error = [&](const std::string& text) -> std::string {
    writeText(dir.file("bad.tum"), text);
    try {
      readTum(dir.file("bad.tum"));
    } catch (const FormatError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error("0 1 2 3 0 0 0 1\n1 1 2 3 0 0 0\n").find("bad.tum:2: 7 values"),
            std::string::npos);
  EXPECT_NE(error("0 1 2 3 0 0 0 1 9\n").find("more than 8"), std::string::npos);
  EXPECT_NE(error("0 1 2 x 0 0 0 1\n").find("'x' is not a finite number"), std::string::npos);
  EXPECT_NE(error("0 1 2 nan 0 0 0 1\n").find("not a finite number"), std::string::npos);
  EXPECT_NE(error("0 1 2 3 0 0 0 2\n").find("quaternion norm"), std::string::npos);
  EXPECT_NE(error("1 1 2 3 0 0 0 1\n0.5 1 2 3 0 0 0 1\n").find("bad.tum:2: stamp"),
            std::string::npos);
  EXPECT_THROW(readTum(dir.file("absent.tum")), IoError);
}

TEST(Trajectory, InterpolatesTranslationLinearlyAndRotationBySlerp) {
  Trajectory t({pose(10.0, 0.0, 0.0), pose(12.0, 4.0, M_PI / 2)});
  const auto p = t.at(10.5);
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ(p->stamp, 10.5);
  EXPECT_TRUE(p->translation.isApprox(Eigen::Vector3d(1.0, 2.0, -1.0)));
  // A quarter of the way from 0 to 90 degrees of yaw.
  const double yaw = Eigen::AngleAxisd(p->rotation).angle();
  EXPECT_NEAR(yaw, M_PI / 8, 1e-12);
  EXPECT_FALSE(t.at(9.9).has_value());
  EXPECT_FALSE(t.at(12.1).has_value());
  EXPECT_TRUE(t.at(12.1, 0.2).has_value());
  EXPECT_FALSE(t.at(NAN).has_value());
  EXPECT_THROW(t.push_back(pose(11.0, 0, 0)), FormatError);
  EXPECT_THROW(Trajectory({pose(1, 0, 0), pose(1, 0, 0)}), FormatError);
}

TEST(Trajectory, TransformAndBack) {
  const StampedPose p = pose(3.0, 1.0, 0.7);
  const StampedPose q = StampedPose::fromTransform(3.0, p.transform());
  EXPECT_TRUE(q.translation.isApprox(p.translation));
  EXPECT_NEAR(q.rotation.angularDistance(p.rotation), 0.0, 1e-12);
  const Eigen::Vector3d x = p.transform() * Eigen::Vector3d(1, 0, 0);
  EXPECT_TRUE(x.isApprox(Eigen::Vector3d(1 + std::cos(0.7), 2 + std::sin(0.7), -1)));
}

// An estimate that is the reference scaled by 0.5, turned 90 degrees about z
// and moved: the rigid alignment leaves the scale error, the similarity one
// finds 2 and no error.
TEST(TrajectoryError, TheSimilarityAlignmentFindsTheScale) {
  using hull_modelling::common::StampedPose;
  using hull_modelling::common::Trajectory;
  Trajectory reference, estimate;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(1, 2, 3);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d p(0.3 * i, std::sin(0.3 * i), 0.1 * i);
    reference.push_back(StampedPose::fromTransform(i, Eigen::Isometry3d(Eigen::Translation3d(p))));
    estimate.push_back(
        StampedPose::fromTransform(i, Eigen::Isometry3d(Eigen::Translation3d(t * (0.5 * p)))));
  }
  const auto rigid = hull_modelling::common::absoluteTrajectoryError(estimate, reference);
  EXPECT_GT(rigid.rmse, 0.5);
  EXPECT_EQ(rigid.scale, 1.0);
  const auto similar =
      hull_modelling::common::absoluteTrajectoryError(estimate, reference, true, true);
  EXPECT_NEAR(similar.scale, 2.0, 1e-9);
  EXPECT_LT(similar.rmse, 1e-9);
  EXPECT_NEAR(similar.path_length, rigid.path_length, 1e-12);
}
