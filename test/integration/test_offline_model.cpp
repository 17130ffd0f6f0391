#include <stdio.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>
#include <opencv2/imgcodecs.hpp>

#include "hull_modelling/DefectReport.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/common/trajectory_eval.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/ros/survey_writer.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"
#include "hull_modelling/tsdf/io.h"
#include "test_support.h"
#include "unit/frames/frames_test_support.h"

using namespace hull_modelling;
using hull_modelling::test::TempDir;

namespace {

using ToolRun = test::CommandResult;

ToolRun run(const std::string& args) {
  return test::runCommand(std::string(OFFLINE_MODEL_EXE) + " " + args);
}

/// Writes the survey of `c` quietly into `dir`, its ground-truth cloud 2 m
/// apart; the bag's path.
std::string writeSurvey(const sim::SurveyConfig& c, const TempDir& dir) {
  conversions::SurveyWriteOptions o;
  o.cloud_spacing = 2.0;
  o.quiet = true;
  return conversions::writeSurvey(c, dir.path(), o).bag_path;
}

size_t lineCount(const std::string& text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

/// A 2 s MAV survey of the hull (20 sweeps of 16 x 512), written once.
class OfflineModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    sim::SurveyConfig c;
    c.world = "hull";
    c.scenario = "mav";
    c.duration = 2.0;
    c.seed = 7;
    c.lidar.rows = 16;
    c.lidar.columns = 512;
    conversions::SurveyWriteOptions o;
    o.cloud_spacing = 1.0;
    o.quiet = true;
    bag_ = conversions::writeSurvey(c, dir_->path(), o).bag_path;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  /// Header stamps of the bag's sweeps, in message order.
  static std::vector<ros::Time> sweepStamps(const std::string& path) {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    std::vector<ros::Time> stamps;
    for (const auto& m : rosbag::View(bag, rosbag::TopicQuery("/ouster/points"))) {
      stamps.push_back(m.instantiate<sensor_msgs::PointCloud2>()->header.stamp);
    }
    return stamps;
  }
  static TempDir* dir_;
  static std::string bag_;
};
TempDir* OfflineModel::dir_ = nullptr;
std::string OfflineModel::bag_;

}  // namespace

TEST_F(OfflineModel, BadArgumentsGiveAOneLineErrorAndANonZeroExit) {
  TempDir out;
  const ToolRun no_bag = run("--out " + out.path());
  EXPECT_NE(no_bag.status, 0);
  const ToolRun missing = run("--bag " + out.file("nothing.bag") + " --out " + out.path());
  EXPECT_NE(missing.status, 0);
  EXPECT_EQ(lineCount(missing.output), 1u) << missing.output;
  EXPECT_NE(missing.output.find("nothing.bag"), std::string::npos) << missing.output;
  EXPECT_NE(run("--bag " + bag_).status, 0);  // no --out
  EXPECT_NE(run("--bag " + bag_ + " --out " + out.path() + " --r-min -1").status, 0);
  EXPECT_NE(run("--bag " + bag_ + " --out " + out.path() + " --r-min 5 --r-max 2").status, 0);
  EXPECT_NE(run("--bag " + bag_ + " --out " + out.path() + " --sectors zero").status, 0);
  EXPECT_NE(run("--bag " + bag_ + " --out " + out.path() + " --no-such-option").status, 0);
  const ToolRun no_topic = run("--bag " + bag_ + " --out " + out.path() + " --topic /nothing");
  EXPECT_NE(no_topic.status, 0);
  EXPECT_NE(no_topic.output.find("/nothing"), std::string::npos) << no_topic.output;
  EXPECT_FALSE(test::fileExists(out.file("trajectory.tum")));
}

TEST_F(OfflineModel, WritesOneBaseLinkPosePerSweepWithTheSweepStamps) {
  TempDir out;
  const ToolRun r = run("--bag " + bag_ + " --out " + out.path() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("20 sweeps:"), std::string::npos) << r.output;
  // The camera saw no marker in 2 s on the quay: the outputs stay in the odometry frame.
  EXPECT_NE(r.output.find("outputs in mav/odom (no usable sighting of the reference marker on "
                          "/mav/camera/image_raw)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("0 skipped"), std::string::npos) << r.output;
  // No temporary file left behind; the MAV never climbs in 2 s, so the model is empty.
  std::vector<std::string> files = out.list();
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"map.tsdf", "mesh_raw.ply", "odometry.tum",
                                             "trajectory.tum"}));
  // Nothing was fused, so ICP never ran and the final estimate is the odometry.
  EXPECT_NE(r.output.find("ICP: 0 accepted, 0 rejected"), std::string::npos) << r.output;
  const common::Trajectory odometry = common::readTum(out.file("odometry.tum"));

  const std::vector<ros::Time> stamps = sweepStamps(bag_);
  ASSERT_EQ(stamps.size(), 20u);
  const common::Trajectory tum = common::readTum(out.file("trajectory.tum"));
  ASSERT_EQ(tum.size(), stamps.size());
  ASSERT_EQ(odometry.size(), stamps.size());
  for (size_t i = 0; i < stamps.size(); ++i) {
    EXPECT_NEAR(tum.poses()[i].stamp, stamps[i].toSec(), 1e-9) << i;
    EXPECT_NEAR(odometry.poses()[i].stamp, stamps[i].toSec(), 1e-9) << i;
    EXPECT_TRUE(tum.poses()[i].transform().isApprox(odometry.poses()[i].transform(), 1e-9)) << i;
  }
  // The first pose starts the odom frame.
  EXPECT_TRUE(tum.poses().front().transform().isApprox(Eigen::Isometry3d::Identity()));

  for (const common::StampedPose& p : tum.poses()) {
    EXPECT_TRUE(p.transform().matrix().allFinite()) << p.stamp;
  }

  // Synchronous mapping (the default) makes a second run give the same file.
  TempDir again;
  ASSERT_EQ(run("--bag " + bag_ + " --out " + again.path() + " --quiet").status, 0);
  EXPECT_EQ(test::readText(again.file("trajectory.tum")),
            test::readText(out.file("trajectory.tum")));

  // Without the TSDF there is no ICP: both files hold the odometry.
  TempDir odometry_only;
  const ToolRun n = run("--bag " + bag_ + " --out " + odometry_only.path() + " --quiet --no-tsdf");
  ASSERT_EQ(n.status, 0) << n.output;
  EXPECT_EQ(test::readText(odometry_only.file("trajectory.tum")),
            test::readText(odometry_only.file("odometry.tum")));
  EXPECT_FALSE(test::fileExists(odometry_only.file("mesh_raw.ply")));
}

TEST_F(OfflineModel, BadIcpOptionsAreRefused) {
  TempDir out;
  for (const std::string bad : {"--icp-iterations 0", "--icp-min-inlier-fraction 2",
                                "--icp-max-translation-step -1", "--icp-max-points x"}) {
    const ToolRun r = run("--bag " + bag_ + " --out " + out.path() + " --quiet " + bad);
    EXPECT_NE(r.status, 0) << bad;
    EXPECT_EQ(lineCount(r.output), 1u) << bad << ": " << r.output;
  }
}

TEST_F(OfflineModel, WithoutTfStaticUsesTheIdentityAndSkipsAMalformedSweep) {
  // The sweeps only, with one of them stripped of its z field.
  TempDir out;
  const std::string path = out.file("sweeps.bag");
  size_t sweeps = 0;
  {
    rosbag::Bag in(bag_, rosbag::bagmode::Read);
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (const auto& m : rosbag::View(in, rosbag::TopicQuery("/ouster/points"))) {
      sensor_msgs::PointCloud2 msg = *m.instantiate<sensor_msgs::PointCloud2>();
      if (sweeps == 5) {
        msg.fields.erase(
            std::remove_if(msg.fields.begin(), msg.fields.end(),
                           [](const sensor_msgs::PointField& f) { return f.name == "z"; }),
            msg.fields.end());
      }
      bag.write("/ouster/points", m.getTime(), msg);
      ++sweeps;
    }
  }
  const ToolRun r = run("--bag " + path + " --out " + out.file("model") + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("no mav/base_link <- mav/os_sensor"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("malformed"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("1 skipped"), std::string::npos) << r.output;
  EXPECT_EQ(common::readTum(out.file("model/trajectory.tum")).size(), sweeps - 1);
  EXPECT_NE(r.output.find("outputs in mav/odom (no images on /mav/camera/image_raw)"),
            std::string::npos)
      << r.output;
}

// The bag's sweeps with images of the reference marker rendered where a known
// hull_T_odom puts the camera along the odometry (deterministic: a first run
// gives it): trajectory.tum comes out in hull, that alignment applied to the
// odometry, as the frames pipeline finds it.
TEST_F(OfflineModel, ExpressesTheOutputsInHullWhenTheCameraSeesTheMarker) {
  TempDir out;
  ASSERT_EQ(run("--bag " + bag_ + " --out " + out.file("first") + " --quiet --no-tsdf").status, 0);
  const common::Trajectory odometry = common::readTum(out.file("first/odometry.tum"));
  const std::vector<ros::Time> stamps = sweepStamps(bag_);
  ASSERT_EQ(odometry.size(), stamps.size());
  const sim::SurveyConfig c;  // the camera mount of the simulated MAV
  const frames::CameraModel camera = test::pinhole(640, 480, 500.0);
  const Eigen::Isometry3d hull_T_odom =
      test::lookAt(Eigen::Vector3d(1.3, -1.9, 0.2), Eigen::Vector3d(0.1, 0.0, 0.0)) *
      (odometry.poses()[2].transform() * c.mav_T_camera).inverse();
  frames::MarkerSpec marker;
  marker.hull_T_tag = frames::referenceTagPose();
  const std::string path = out.file("marker.bag");
  {
    rosbag::Bag in(bag_, rosbag::bagmode::Read);
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    for (const auto& m : rosbag::View(
             in, rosbag::TopicQuery(std::vector<std::string>{"/ouster/points", "/tf_static"}))) {
      bag.write(m.getTopic(), m.getTime(), m);
    }
    for (size_t i = 2; i < stamps.size(); i += 6) {
      const Eigen::Isometry3d hull_T_camera =
          hull_T_odom * odometry.poses()[i].transform() * c.mav_T_camera;
      const frames::GrayImage image =
          test::renderMarkers({marker}, camera, hull_T_camera, 1.0, 3, static_cast<uint32_t>(i));
      sensor_msgs::Image msg;
      msg.header.stamp = stamps[i];
      msg.header.frame_id = "mav/camera_optical";
      msg.width = image.width;
      msg.height = image.height;
      msg.encoding = "mono8";
      msg.step = image.width;
      msg.data = image.data;
      bag.write("/mav/camera/image_raw", msg.header.stamp, msg);
      sensor_msgs::CameraInfo info;
      info.header = msg.header;
      info.width = image.width;
      info.height = image.height;
      info.distortion_model = "plumb_bob";
      info.D = {0, 0, 0, 0, 0};
      info.K = {camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1};
      bag.write("/mav/camera/camera_info", msg.header.stamp, info);
    }
  }
  const ToolRun r = run("--bag " + path + " --out " + out.file("model") + " --quiet --no-tsdf");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("outputs in hull"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("3 sightings accepted"), std::string::npos) << r.output;
  const common::Trajectory in_hull = common::readTum(out.file("model/trajectory.tum"));
  const common::Trajectory in_odom = common::readTum(out.file("model/odometry.tum"));
  ASSERT_EQ(in_hull.size(), in_odom.size());
  for (size_t i = 0; i < in_hull.size(); ++i) {
    const Eigen::Isometry3d expected = hull_T_odom * in_odom.poses()[i].transform();
    EXPECT_LT((in_hull.poses()[i].transform().translation() - expected.translation()).norm(), 0.02)
        << i;
  }
  // Asked to stay in the odometry frame, it does.
  const ToolRun odom =
      run("--bag " + path + " --out " + out.file("odom") + " --quiet --no-tsdf --no-hull");
  ASSERT_EQ(odom.status, 0) << odom.output;
  EXPECT_NE(odom.output.find("outputs in mav/odom (--no-hull)"), std::string::npos) << odom.output;
  EXPECT_EQ(test::readText(out.file("odom/trajectory.tum")),
            test::readText(out.file("odom/odometry.tum")));
}

TEST(OfflineModelTsdf, FusesAlongGivenPosesIntoAMapWhoseSurfaceIsTheQuay) {
  // 6 s of the MAV climbing from the quay, the ship held still so that the quay
  // does not move in `hull`.
  TempDir dir;
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "mav";
  c.duration = 6.0;
  c.lidar.rows = 32;
  c.lidar.columns = 512;
  c.mav_camera_rate = 0.0;
  c.motion = sim::VesselMotionConfig();
  c.motion.stopWaves();
  c.motion.tide_amplitude = 0.0;
  const std::string bag = writeSurvey(c, dir);
  TempDir out;
  const ToolRun r = run("--bag " + bag + " --out " + out.path() + " --poses " +
                        dir.file("ground_truth/mav.tum") + " --voxel-size 0.1 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("sweeps fused"), std::string::npos) << r.output;
  const common::TriangleMesh mesh = common::readPly(out.file("mesh_raw.ply"));
  EXPECT_GT(mesh.triangles.size(), 1000u);
  const tsdf::TsdfLayer layer = tsdf::loadLayer(out.file("map.tsdf"));
  EXPECT_FLOAT_EQ(layer.voxelSize(), 0.1f);
  // Down a vertical 8 m from the take-off pad (nearer, the LiDAR's lowest beam
  // passes over the ground), the TSDF changes sign at the quay top (2.5 m above
  // the water; in `hull`, 1 m above the marker).
  const sim::World world = sim::makeHullWorld(c.hull);
  const Eigen::Vector3d pad_earth(0.5 * c.hull.length + 8.0 + 8.0,
                                  0.5 * c.hull.beam * 1.05 + c.hull.quay_gap + 6.0, 0.0);
  const Eigen::Vector3d pad = world.earth_T_hull.inverse() * pad_earth;
  const double quay_z =
      (world.earth_T_hull.inverse() * Eigen::Vector3d(0, 0, c.hull.quay_height)).z();
  double crossing = NAN;
  const tsdf::TsdfVoxel* above = nullptr;
  Eigen::Vector3f above_centre = Eigen::Vector3f::Zero();
  for (double z = quay_z + 1.0; z > quay_z - 1.0; z -= 0.1) {
    const tsdf::Index3 g = layer.globalIndexOf(Eigen::Vector3d(pad.x(), pad.y(), z).cast<float>());
    const tsdf::TsdfVoxel* v = layer.voxel(g);
    if (v == nullptr || v->weight <= 0) continue;
    const Eigen::Vector3f centre = layer.voxelCentre(g);
    if (above && above->distance > 0 && v->distance <= 0) {
      const double s = above->distance / (above->distance - v->distance);
      crossing = above_centre.z() + s * (centre.z() - above_centre.z());
      break;
    }
    above = v;
    above_centre = centre;
  }
  ASSERT_TRUE(std::isfinite(crossing)) << "no zero crossing above the pad";
  EXPECT_NEAR(crossing, quay_z, 0.05);
  // Along given poses ICP is off unless asked for; trajectory.tum holds the poses used.
  EXPECT_NE(r.output.find("ICP off"), std::string::npos) << r.output;
  const common::Trajectory truth = common::readTum(dir.file("ground_truth/mav.tum"));
  const common::Trajectory used = common::readTum(out.file("trajectory.tum"));
  ASSERT_GT(used.size(), 50u);
  for (const common::StampedPose& p : used.poses()) {
    const auto t = truth.at(p.stamp);
    ASSERT_TRUE(t) << p.stamp;
    EXPECT_LT((t->translation - p.translation).norm(), 1e-6) << p.stamp;
  }

  // Poses that start to drift by 10 cm/s (and 0.5 deg/s in yaw) once the MAV is
  // 2.5 m up (fusion starts at 1.5 m, ICP 10 sweeps later): with --icp the corrected trajectory
  // stays much nearer the truth.
  std::vector<common::StampedPose> drifted;
  const double z0 = truth.poses().front().translation.z();
  double t0 = truth.endTime();
  for (const common::StampedPose& p : truth.poses()) {
    if (p.translation.z() > z0 + 2.5) {
      t0 = p.stamp;
      break;
    }
  }
  ASSERT_LT(t0, truth.endTime() - 1.9) << "the MAV does not climb early enough";
  for (const common::StampedPose& p : truth.poses()) {
    const double dt = std::max(0.0, p.stamp - t0);
    Eigen::Isometry3d drift = Eigen::Isometry3d::Identity();
    drift.linear() = Eigen::AngleAxisd(0.5 * M_PI / 180.0 * dt, Eigen::Vector3d::UnitZ()).matrix();
    drift.translation() = Eigen::Vector3d(0.06, -0.06, 0.05) * dt;
    // About the first pose, as an odometry frame started there would drift.
    const Eigen::Isometry3d first = truth.poses().front().transform();
    drifted.push_back(common::StampedPose::fromTransform(
        p.stamp, first * drift * first.inverse() * p.transform()));
  }
  common::writeTum(dir.file("drifted.tum"), common::Trajectory(drifted));
  TempDir corrected_out;
  const ToolRun with_icp = run("--bag " + bag + " --out " + corrected_out.path() + " --poses " +
                               dir.file("drifted.tum") + " --voxel-size 0.1 --quiet --icp");
  ASSERT_EQ(with_icp.status, 0) << with_icp.output;
  EXPECT_NE(with_icp.output.find("corrected by ICP"), std::string::npos) << with_icp.output;
  const common::Trajectory corrected = common::readTum(corrected_out.file("trajectory.tum"));
  const common::Trajectory drifting(drifted);
  // Errors over the last 1.5 s.
  double drift_error = 0.0, corrected_error = 0.0;
  size_t n = 0;
  for (const common::StampedPose& p : corrected.poses()) {
    if (p.stamp < corrected.endTime() - 1.5) continue;
    const Eigen::Vector3d t = truth.at(p.stamp)->translation;
    corrected_error += (p.translation - t).norm();
    drift_error += (drifting.at(p.stamp)->translation - t).norm();
    ++n;
  }
  ASSERT_GT(n, 10u);
  drift_error /= n;
  corrected_error /= n;
  EXPECT_GT(drift_error, 0.08);
  EXPECT_LT(corrected_error, 0.5 * drift_error) << with_icp.output;
}

// The camera's images placed on the model along the given poses: one in 10,
// and an image a DefectReport (recorded after it) names; the footprints'
// distances against the true world, the saved images and the coverage files.
TEST(OfflineModelFootprints, PlacesTheImagesOnTheModelAndWritesTheCoverage) {
  TempDir dir;
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "mav";
  // From 33 s into the mission: the MAV arrives at its look at the reference
  // marker, 5 m from the hull, and holds there.
  c.skip = 33.0;
  c.duration = 8.0;
  c.lidar.rows = 32;
  c.lidar.columns = 512;
  c.mav_camera_rate = 5.0;
  c.motion = sim::VesselMotionConfig();
  c.motion.stopWaves();
  c.motion.tide_amplitude = 0.0;
  const std::string bag = writeSurvey(c, dir);
  std::vector<ros::Time> stamps;
  {
    rosbag::Bag b(bag, rosbag::bagmode::Read);
    for (const auto& m : rosbag::View(b, rosbag::TopicQuery("/mav/camera/image_raw"))) {
      stamps.push_back(m.instantiate<sensor_msgs::Image>()->header.stamp);
    }
  }
  ASSERT_GE(stamps.size(), 25u);
  const size_t named = 13;  // not one of every 10
  {
    rosbag::Bag b(bag, rosbag::bagmode::Append);
    hull_modelling::DefectReport r;
    r.header.stamp = stamps[named];
    r.header.frame_id = "mav/camera_optical";
    r.score = 0.8f;
    r.label = "corrosion";
    b.write("/mav/defect_reports", stamps[named] + ros::Duration(0.5), r);
    r.header.stamp = stamps[10];
    r.score = 0.6f;
    r.label = "crack";
    b.write("/mav/defect_reports", stamps[10] + ros::Duration(0.1), r);
  }
  TempDir out;
  const ToolRun r =
      run("--bag " + bag + " --out " + out.path() + " --poses " + dir.file("ground_truth/mav.tum") +
          " --voxel-size 0.1 --height-threshold -100 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  ASSERT_NE(r.output.find("coverage: "), std::string::npos) << r.output;
  const std::vector<frames::Footprint> footprints =
      frames::readFootprintsCsv(out.file("footprints.csv"));
  ASSERT_GE(footprints.size(), 2u) << r.output;
  EXPECT_LE(footprints.size(), (stamps.size() + 9) / 10 + 1);
  // The true distance along each centre ray (the world held still, poses in hull).
  const sim::World world = sim::makeWorld(c);
  sim::RayCaster caster(world);
  caster.setState(world.earth_T_hull, world.water_level);
  bool found_named = false, found_tenth = false;
  for (const frames::Footprint& f : footprints) {
    EXPECT_EQ(f.source, frames::HitSource::kMesh);
    const Eigen::Vector3d o = world.earth_T_hull * f.camera_position;
    const Eigen::Vector3d d =
        world.earth_T_hull.linear() * (f.camera_orientation * Eigen::Vector3d::UnitZ());
    const sim::RayHit truth = caster.cast(o, d, 0.05, 100.0, sim::WaterMode::kStop);
    ASSERT_TRUE(truth.hit);
    EXPECT_NEAR(f.distance, truth.distance, 0.10) << f.stamp;
    // Its image, saved as a PNG of the camera's size.
    const cv::Mat png = cv::imread(out.file(f.image_file), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(png.cols, c.mav_camera.width) << f.image_file;
    EXPECT_EQ(png.rows, c.mav_camera.height) << f.image_file;
    if (std::abs(f.stamp - stamps[named].toSec()) < 1e-6) {
      found_named = true;
      EXPECT_TRUE(f.defect);
      EXPECT_TRUE(f.selected_by_report);
      EXPECT_EQ(f.label, "corrosion");
    } else if (std::abs(f.stamp - stamps[10].toSec()) < 1e-6) {
      found_tenth = true;
      EXPECT_TRUE(f.defect);
      EXPECT_FALSE(f.selected_by_report);
      EXPECT_EQ(f.label, "crack");
    } else {
      EXPECT_FALSE(f.defect);
    }
  }
  EXPECT_TRUE(found_named) << r.output;
  EXPECT_TRUE(found_tenth) << r.output;
  size_t pngs = 0;
  for (const auto& e : std::filesystem::directory_iterator(out.file("images"))) {
    pngs += e.path().extension() == ".png";
  }
  EXPECT_EQ(pngs, footprints.size());
  const std::string json = test::readText(out.file("footprints.json"));
  EXPECT_NE(json.find("\"footprints\": " + std::to_string(footprints.size())), std::string::npos);
  // The coverage: one coloured triangle per model triangle, and some of it seen.
  const common::TriangleMesh model = common::readPly(out.file("mesh.ply"));
  const common::TriangleMesh coverage = common::readPly(out.file("coverage.ply"));
  EXPECT_EQ(coverage.triangles.size(), model.triangles.size());
  ASSERT_NE(coverage.vertices.scalar("coverage_count"), nullptr);
  const std::string cj = test::readText(out.file("coverage.json"));
  const size_t at = cj.find("\"covered_share\": ");
  ASSERT_NE(at, std::string::npos);
  const double share = std::strtod(cj.c_str() + at + 17, nullptr);
  EXPECT_GT(share, 0.0);
  EXPECT_LT(share, 1.0);
  char printed[32];
  std::snprintf(printed, sizeof(printed), "coverage: %.1f %%", 100 * share);
  EXPECT_NE(r.output.find(printed), std::string::npos) << r.output;
}

// On the second pass, 3 m deep, where the shell leans out 47 degrees over the
// AUV and its tilt unit pitches the sonar up to meet it square.
TEST(OfflineModelSonar, BuildsTheInspectionMapOfAnAuvBagOnTheTrueHull) {
  TempDir dir;
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "auv";
  c.skip = 240.0;
  c.duration = 6.0;
  c.auv_camera_rate = 0.0;
  const std::string bag = writeSurvey(c, dir);
  ASSERT_LT(sim::SurveySimulator(c).trajectory().state(c.start_time + 3.0).tilt, -0.6);
  // Along the true poses: the map in `hull`, against the true hull.
  TempDir out;
  const ToolRun r = run("--pipeline sonar --bag " + bag + " --out " + out.path() + " --poses " +
                        dir.file("ground_truth/auv.tum") + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("pings used, 0 skipped"), std::string::npos) << r.output;
  const common::TriangleMesh cloud = common::readPly(out.file("sonar_cloud.ply"));
  ASSERT_GT(cloud.vertices.size(), 500u);
  const mesh::ClosestPointQuery truth(common::readPly(dir.file("ground_truth/mesh.ply")));
  const auto shareWithin = [&](const std::vector<Eigen::Vector3f>& points, double d) {
    size_t k = 0;
    for (const Eigen::Vector3f& p : points) k += truth.closest(p.cast<double>(), d).found();
    return points.empty() ? 0.0 : double(k) / points.size();
  };
  // The figures: where the shell is square to the sonar, 90 % of the
  // cloud within 0.05 m; 95 % within 0.20 m; 95 % of the voxels within one voxel.
  EXPECT_GE(shareWithin(cloud.vertices.points, 0.05), 0.90);
  EXPECT_GE(shareWithin(cloud.vertices.points, 0.20), 0.95);
  octomap::OcTree tree(out.file("inspection_map.bt"));
  std::vector<Eigen::Vector3f> voxels;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (tree.isNodeOccupied(*it)) voxels.emplace_back(it.getX(), it.getY(), it.getZ());
  }
  ASSERT_GT(voxels.size(), 20u);
  EXPECT_GE(shareWithin(voxels, tree.getResolution()), 0.95);
  EXPECT_TRUE(test::fileExists(out.file("inspection_map.bt")));
  const std::string summary = test::readText(out.file("sonar_summary.json"));
  EXPECT_NE(summary.find("\"topic\": \"/auv/sonar/image\""), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"coverage_m2\""), std::string::npos) << summary;

  // Along the bag's own tf: the map in the root of the sonar's tree.
  TempDir odom;
  const ToolRun t = run("--pipeline sonar --bag " + bag + " --out " + odom.path() + " --quiet");
  ASSERT_EQ(t.status, 0) << t.output;
  EXPECT_NE(t.output.find("in auv/odom"), std::string::npos) << t.output;
}

TEST_F(OfflineModel, SonarPipelineOnABagWithoutSonarSaysSo) {
  TempDir out;
  const ToolRun r = run("--pipeline sonar --bag " + bag_ + " --out " + out.path() + " --quiet");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("the bag holds no ProjectedSonarImage topic"), std::string::npos)
      << r.output;
  EXPECT_EQ(lineCount(r.output), 1u) << r.output;
  const ToolRun bad =
      run("--pipeline sonar --bag " + bag_ + " --out " + out.path() + " --cfar xyz --quiet");
  EXPECT_NE(bad.status, 0);
}

// --pipeline auv: the camera's odometry scaled by the sonar, against the true
// base_link (the camera rides on the tilt unit, whose lever arm the rigid
// alignment mostly absorbs), beside the sonar's map.
TEST(OfflineModelAuv, ScalesTheVisualOdometryOfAnAuvBagToTheTruePath) {
  TempDir dir;
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "auv";
  c.seed = 7;
  c.duration = 20.0;
  const std::string bag = writeSurvey(c, dir);
  TempDir out;
  const ToolRun r = run("--pipeline auv --bag " + bag + " --out " + out.path() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("1 map(s)"), std::string::npos) << r.output;
  const common::Trajectory truth = common::readTum(dir.file("ground_truth/auv.tum"));
  const common::Trajectory visual = common::readTum(out.file("vo_trajectory.tum"));
  const common::Trajectory metric = common::readTum(out.file("metric_trajectory.tum"));
  ASSERT_GT(visual.size(), 80u);
  ASSERT_GT(metric.size(), 60u);
  // The odometry's true scale, from the similarity that fits it to the truth,
  // against the last estimate of scale.csv.
  const common::TrajectoryError sim3 = common::absoluteTrajectoryError(visual, truth, true, true);
  std::vector<std::string> rows;
  std::stringstream csv(test::readText(out.file("scale.csv")));
  for (std::string line; std::getline(csv, line);) rows.push_back(line);
  ASSERT_GT(rows.size(), 100u);
  EXPECT_EQ(rows[0].rfind("# stamp,scale,", 0), 0u) << rows[0];
  const double scale = std::stod(rows.back().substr(rows.back().find(',') + 1));
  EXPECT_NEAR(scale / sim3.scale, 1.0, 0.03) << scale << " against " << sim3.scale;
  // The metric path, aligned without a scale.
  const common::TrajectoryError se3 = common::absoluteTrajectoryError(metric, truth, true, false);
  ASSERT_GT(se3.path_length, 2.0);
  EXPECT_LT(se3.rmse / se3.path_length, 0.02) << se3.rmse << " m over " << se3.path_length;
  const std::string summary = test::readText(out.file("auv_summary.json"));
  EXPECT_NE(summary.find("\"maps\": 1"), std::string::npos) << summary;
  EXPECT_TRUE(test::fileExists(out.file("inspection_map.bt")));
  EXPECT_TRUE(test::fileExists(out.file("sonar_cloud.ply")));
}

TEST_F(OfflineModel, AuvPipelineOnABagWithoutCameraOrSonarSaysSo) {
  TempDir out;
  // The MAV bag: no sonar.
  const ToolRun r = run("--pipeline auv --bag " + bag_ + " --out " + out.path() + " --quiet");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("the bag holds no ProjectedSonarImage topic"), std::string::npos)
      << r.output;
  EXPECT_EQ(lineCount(r.output), 1u) << r.output;
  // An AUV bag without its camera.
  TempDir dir;
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "auv";
  c.duration = 2.0;
  c.auv_camera_rate = 0.0;
  const std::string bag = writeSurvey(c, dir);
  const ToolRun n = run("--pipeline auv --bag " + bag + " --out " + out.path() + " --quiet");
  EXPECT_NE(n.status, 0);
  EXPECT_NE(n.output.find("no usable camera_info on /auv/camera/camera_info"), std::string::npos)
      << n.output;
  EXPECT_EQ(lineCount(n.output), 1u) << n.output;
}
