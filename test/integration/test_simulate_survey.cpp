#include <sys/wait.h>

#include <cstdlib>

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/ros/survey_writer.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::readText;
using hull_modelling::test::TempDir;

namespace {

sim::SurveyConfig smallSurvey(uint32_t seed) {
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "mav";
  c.duration = 1.5;
  c.seed = seed;
  c.lidar.rows = 16;
  c.lidar.columns = 512;
  return c;
}

conversions::SurveyWriteOptions quick() {
  conversions::SurveyWriteOptions o;
  o.cloud_spacing = 1.0;
  o.quiet = true;
  return o;
}

int run(const std::string& args) {
  const int status =
      std::system((std::string(SIMULATE_SURVEY_EXE) + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST(SimulateSurvey, BagHoldsTheSweepsTfAndGroundTruthEqualToTheTumFile) {
  TempDir dir;
  const auto r = conversions::writeSurvey(smallSurvey(3), dir.path(), quick());
  EXPECT_EQ(r.bag_path, dir.file("mav.bag"));
  EXPECT_EQ(r.sweeps, 15u);  // 1.5 s at 10 Hz, each sweep complete within the survey
  EXPECT_EQ(r.poses, 76u);   // 50 Hz from 0 to 1.5 s
  const common::Trajectory tum = common::readTum(dir.file("ground_truth/mav.tum"));
  ASSERT_EQ(tum.size(), r.poses);

  rosbag::Bag bag(r.bag_path, rosbag::bagmode::Read);
  size_t clouds = 0, poses = 0, tfs = 0, statics = 0;
  double last_cloud = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (const auto c = m.instantiate<sensor_msgs::PointCloud2>()) {
      EXPECT_EQ(c->header.frame_id, "mav/os_sensor");
      EXPECT_EQ(c->height, 16u);
      EXPECT_EQ(c->width, 512u);
      EXPECT_EQ(c->point_step, 48u);
      if (clouds) {
        EXPECT_NEAR(c->header.stamp.toSec() - last_cloud, 0.1, 1e-6);
      }
      last_cloud = c->header.stamp.toSec();
      EXPECT_EQ(m.getTime(), c->header.stamp);
      ++clouds;
    } else if (const auto p = m.instantiate<geometry_msgs::PoseStamped>()) {
      ASSERT_LT(poses, tum.size());
      const common::StampedPose& t = tum.poses()[poses];
      EXPECT_EQ(p->header.frame_id, "hull");
      EXPECT_NEAR(p->header.stamp.toSec(), t.stamp, 1e-9);
      EXPECT_NEAR(p->pose.position.x, t.translation.x(), 1e-8);
      EXPECT_NEAR(p->pose.position.y, t.translation.y(), 1e-8);
      EXPECT_NEAR(p->pose.position.z, t.translation.z(), 1e-8);
      const Eigen::Quaterniond q(p->pose.orientation.w, p->pose.orientation.x,
                                 p->pose.orientation.y, p->pose.orientation.z);
      EXPECT_NEAR(q.angularDistance(t.rotation), 0.0, 1e-7);
      ++poses;
    } else if (const auto tf = m.instantiate<tf2_msgs::TFMessage>()) {
      for (const auto& t : tf->transforms) {
        if (m.getTopic() == "/tf_static") {
          EXPECT_EQ(t.header.frame_id, "mav/base_link");
          EXPECT_EQ(t.child_frame_id, "mav/os_sensor");
          ++statics;
        } else {
          EXPECT_EQ(t.header.frame_id, "mav/odom");
          EXPECT_EQ(t.child_frame_id, "mav/base_link");
          ++tfs;
        }
      }
    }
  }
  EXPECT_EQ(clouds, 15u);
  EXPECT_EQ(poses, tum.size());
  EXPECT_EQ(tfs, tum.size());
  EXPECT_EQ(statics, 1u);
  // The ground-truth model and the parameters are there and readable.
  const common::TriangleMesh mesh = common::readPly(dir.file("ground_truth/mesh.ply"));
  EXPECT_GT(mesh.triangles.size(), 10000u);
  EXPECT_GT(common::readPly(dir.file("ground_truth/cloud.ply")).vertices.size(), 1000u);
  EXPECT_NE(readText(dir.file("ground_truth/parameters.json")).find("\"columns\": 512"),
            std::string::npos);
  EXPECT_NE(readText(dir.file("ground_truth/extrinsics.json")).find("hull_T_tag"),
            std::string::npos);
  EXPECT_FALSE(test::fileExists(dir.file("mav.bag.tmp")));
}

TEST(SimulateSurvey, TheSameSeedGivesTheSameBag) {
  TempDir a, b, c;
  conversions::writeSurvey(smallSurvey(5), a.path(), quick());
  conversions::writeSurvey(smallSurvey(5), b.path(), quick());
  conversions::writeSurvey(smallSurvey(6), c.path(), quick());
  const std::string bag_a = readText(a.file("mav.bag"));
  EXPECT_GT(bag_a.size(), 1000000u);
  EXPECT_TRUE(bag_a == readText(b.file("mav.bag")));
  EXPECT_FALSE(bag_a == readText(c.file("mav.bag")));
  EXPECT_EQ(readText(a.file("ground_truth/mav.tum")), readText(b.file("ground_truth/mav.tum")));
}

TEST(SimulateSurvey, ToolRejectsBadArgumentsWithANonZeroExit) {
  TempDir dir;
  EXPECT_NE(run("--world moon --out " + dir.path()), 0);
  EXPECT_NE(run("--world hull"), 0);  // no --out
  EXPECT_NE(run("--world hull --duration -3 --out " + dir.path()), 0);
  EXPECT_NE(run("--world tank --scenario auv --out " + dir.path()), 0);  // no water
  EXPECT_EQ(run("--world tank --scenario mav --duration 0.3 --rows 8 --columns 512 "
                "--cloud-spacing 2 --quiet --out " +
                dir.path()),
            0);
  EXPECT_TRUE(test::fileExists(dir.file("mav.bag")));
}
