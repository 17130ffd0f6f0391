#include <sys/wait.h>

#include <cstdlib>

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/buffer_core.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <hull_modelling/ProjectedSonarImage.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/leica/export.h"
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
  return test::runCommand(std::string(SIMULATE_SURVEY_EXE) + " " + args).status;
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
  size_t clouds = 0, poses = 0, tfs = 0, statics = 0, images = 0;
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
    } else if (const auto image = m.instantiate<sensor_msgs::Image>()) {
      EXPECT_EQ(image->header.frame_id, "mav/camera_optical");
      EXPECT_EQ(image->encoding, "rgb8");
      EXPECT_EQ(image->data.size(), image->step * image->height);
      ++images;
    } else if (const auto info = m.instantiate<sensor_msgs::CameraInfo>()) {
      EXPECT_EQ(info->width, 640u);
      EXPECT_GT(info->K[0], 100.0);
    } else if (const auto tf = m.instantiate<tf2_msgs::TFMessage>()) {
      for (const auto& t : tf->transforms) {
        if (m.getTopic() == "/tf_static") {
          EXPECT_EQ(t.header.frame_id, "mav/base_link");
          EXPECT_TRUE(t.child_frame_id == "mav/os_sensor" ||
                      t.child_frame_id == "mav/camera_optical")
              << t.child_frame_id;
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
  EXPECT_EQ(statics, 2u);
  EXPECT_EQ(images, 2u);  // 1 Hz from the start
  EXPECT_EQ(r.images, 2u);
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
  EXPECT_NE(run("--world tank --scenario boat --out " + dir.path()), 0);
  EXPECT_EQ(run("--world tank --scenario mav --duration 0.3 --rows 8 --columns 512 "
                "--cloud-spacing 2 --quiet --out " +
                dir.path()),
            0);
  EXPECT_TRUE(test::fileExists(dir.file("mav.bag")));
}

// The AUV surveys the flooded tank from inside; the ground truth of a dry (MAV)
// run already has the AUV's odometry frame.
TEST(SimulateSurvey, ToolSurveysTheFloodedTankWithTheAuv) {
  TempDir dir;
  ASSERT_EQ(run("--world tank --scenario auv --duration 0.5 --auv-camera-rate 0 "
                "--cloud-spacing 2 --quiet --out " +
                dir.path()),
            0);
  EXPECT_TRUE(test::fileExists(dir.file("auv.bag")));
  EXPECT_TRUE(test::fileExists(dir.file("ground_truth/auv.tum")));
  TempDir mav;
  ASSERT_EQ(run("--world tank --scenario mav --duration 0.2 --rows 8 --columns 512 "
                "--cloud-spacing 2 --quiet --out " +
                mav.path()),
            0);
  const std::string extrinsics = readText(mav.file("ground_truth/extrinsics.json"));
  const size_t auv = extrinsics.find("\"auv\"");
  ASSERT_NE(auv, std::string::npos) << extrinsics;
  EXPECT_NE(extrinsics.find("earth_T_odom", auv), std::string::npos) << extrinsics;
}

TEST(SimulateSurvey, CalmStopsTheWavesButNotTheTide) {
  TempDir calm, waves;
  const std::string args =
      " --world hull --scenario mav --duration 0.2 --rows 8 --columns 512 --cloud-spacing 2 "
      "--quiet --out ";
  ASSERT_EQ(run("--calm" + args + calm.path()), 0);
  ASSERT_EQ(run(args + waves.path()), 0);
  const std::string c = readText(calm.file("ground_truth/parameters.json"));
  const std::string w = readText(waves.file("ground_truth/parameters.json"));
  for (const char* key :
       {"\"heave_amplitude\": 0,", "\"roll_amplitude\": 0,", "\"pitch_amplitude\": 0,"}) {
    EXPECT_NE(c.find(key), std::string::npos) << key << "\n" << c;
    EXPECT_EQ(w.find(key), std::string::npos) << key << "\n" << w;
  }
  EXPECT_NE(c.find("\"tide_amplitude\": 0.3"), std::string::npos) << c;
}

TEST(SimulateSurvey, AuvBagHoldsSonarPingsAndUnderwaterImages) {
  TempDir dir;
  sim::SurveyConfig c = smallSurvey(4);
  c.scenario = "auv";
  c.duration = 1.0;
  const auto r = conversions::writeSurvey(c, dir.path(), quick());
  EXPECT_EQ(r.pings, 11u);  // 10 Hz from 0 to 1 s
  EXPECT_EQ(r.images, 6u);  // 5 Hz
  rosbag::Bag bag(r.bag_path, rosbag::bagmode::Read);
  // The tilt unit on /tf, the sonar and the camera on it in /tf_static.
  tf2::BufferCore tf(ros::Duration(100.0));
  for (const rosbag::MessageInstance& m :
       rosbag::View(bag, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static"}))) {
    const auto msg = m.instantiate<tf2_msgs::TFMessage>();
    ASSERT_TRUE(msg);
    for (const auto& t : msg->transforms) tf.setTransform(t, "bag", m.getTopic() == "/tf_static");
  }
  const sim::SurveySimulator simulator(c);
  size_t pings = 0, images = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (const auto p = m.instantiate<hull_modelling::ProjectedSonarImage>()) {
      EXPECT_EQ(p->header.frame_id, "auv/sonar");
      // Pitched up to face the shell, which leans out over the first pass.
      const double tilt = simulator.trajectory().state(p->header.stamp.toSec()).tilt;
      EXPECT_LT(tilt, -0.15);
      const Eigen::Isometry3d base_T_sonar =
          tf2::transformToEigen(tf.lookupTransform("auv/base_link", "auv/sonar", p->header.stamp));
      EXPECT_TRUE(base_T_sonar.isApprox(c.auvTSonar(tilt), 1e-6));
      EXPECT_FALSE(base_T_sonar.isApprox(c.auvTSonar(0.0), 1e-3));
      EXPECT_EQ(p->image.beam_count, 256u);
      EXPECT_EQ(p->beam_directions.size(), 256u);
      EXPECT_EQ(p->image.dtype, hull_modelling::SonarImageData::DTYPE_UINT8);
      EXPECT_EQ(p->image.data.size(), p->ranges.size() * p->image.beam_count);
      // Beam b at azimuth a points along (0, -sin a, cos a): the outer beams are
      // mirror images, the fan is symmetric.
      EXPECT_NEAR(p->beam_directions.front().y, -p->beam_directions.back().y, 1e-6);
      EXPECT_NEAR(p->beam_directions.front().x, 0.0, 1e-9);
      ++pings;
    } else if (const auto image = m.instantiate<sensor_msgs::Image>()) {
      EXPECT_EQ(image->encoding, "mono8");
      EXPECT_EQ(image->header.frame_id, "auv/camera_optical");
      ++images;
    }
  }
  EXPECT_EQ(pings, r.pings);
  EXPECT_EQ(images, r.images);
  EXPECT_TRUE(test::fileExists(dir.file("ground_truth/auv.tum")));
}

TEST(SimulateSurvey, LeicaScenarioWritesAReadableExportWithTheGroundTruth) {
  TempDir dir;
  sim::SurveyConfig c = smallSurvey(7);
  c.scenario = "leica";
  c.leica.angular_step = 0.01;
  const auto r = conversions::writeSurvey(c, dir.path(), quick());
  EXPECT_EQ(r.export_path, dir.file("leica/survey.xml"));
  EXPECT_GT(r.scan_points, 1000u);
  const leica::Export back = leica::readExport(r.export_path);
  EXPECT_EQ(back.scanPointCount(), r.scan_points);
  EXPECT_NE(back.findPoint("marker_c0"), nullptr);
  EXPECT_TRUE(test::fileExists(dir.file("ground_truth/mesh.ply")));
  EXPECT_NE(readText(dir.file("ground_truth/extrinsics.json")).find("leica_grid_origin_of_earth"),
            std::string::npos);
}
