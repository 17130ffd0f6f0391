// Drives the image_footprints node (started by image_footprints.test) with the
// camera images, LiDAR sweeps and tf of a simulated MAV survey of the ship,
// replayed image by image, the true hull mesh published as shape_msgs/Mesh (as
// the tsdf_mapper's ~mesh) and two defect reports, and checks the footprints
// against the true centre-ray hits, the markers, the saved files and the
// counting of images that cannot be placed.
//
// The bag's /tf holds the drifting odometry mav/odom -> mav/base_link; the
// replay adds hull -> mav/odom from the ground truth (what the marker alignment
// publishes), so the camera poses the node looks up in `hull` are the true ones.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <shape_msgs/Mesh.h>
#include <std_msgs/Float64.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>
#include <opencv2/imgcodecs.hpp>

#include <hull_modelling/DefectReport.h>
#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/ros/footprint_parameters.h"
#include "hull_modelling/ros/mesh_conversions.h"
#include "hull_modelling/ros/survey_writer.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"
#include "image_footprints_params.h"
#include "ros_test_support.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::Latest;
using hull_modelling::test::TempDir;

namespace {

const std::string kNode = "/image_footprints";

/// The markers rviz would show on ~footprints, by namespace and id.
class MarkerState {
 public:
  explicit MarkerState(ros::NodeHandle& nh) {
    sub_ = nh.subscribe<visualization_msgs::MarkerArray>(
        kNode + "/footprints", 100, [this](const visualization_msgs::MarkerArray::ConstPtr& a) {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const visualization_msgs::Marker& m : a->markers) {
            if (m.action == visualization_msgs::Marker::DELETE) {
              markers_.erase({m.ns, m.id});
            } else {
              markers_[{m.ns, m.id}] = m;
            }
          }
        });
  }
  bool connected() const { return sub_.getNumPublishers() > 0; }
  std::map<std::pair<std::string, int>, visualization_msgs::Marker> markers() {
    std::lock_guard<std::mutex> lock(mutex_);
    return markers_;
  }
  size_t count(const std::string& ns) {
    std::lock_guard<std::mutex> lock(mutex_);
    size_t n = 0;
    for (const auto& m : markers_) n += m.first.first == ns;
    return n;
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::map<std::pair<std::string, int>, visualization_msgs::Marker> markers_;
};

struct Replay {
  std::vector<geometry_msgs::TransformStamped> statics;
  /// hull -> mav/odom and mav/odom -> mav/base_link, one pair per odometry stamp
  /// (and any other transform of the bag's /tf on its own).
  std::vector<std::vector<geometry_msgs::TransformStamped>> tf;
  std::vector<sensor_msgs::Image> images;
  std::vector<sensor_msgs::PointCloud2> sweeps;
  sensor_msgs::CameraInfo camera_info;
};

Replay readSurvey(const std::string& bag_path, const std::string& truth_path) {
  Replay r;
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  // hull <- mav/base_link, interpolated at the odometry's stamps.
  const common::Trajectory truth = common::readTum(truth_path);
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (m.getTopic() == "/tf_static") {
      r.statics = m.instantiate<tf2_msgs::TFMessage>()->transforms;
    } else if (m.getTopic() == "/tf") {
      const tf2_msgs::TFMessage::ConstPtr msg = m.instantiate<tf2_msgs::TFMessage>();
      for (const geometry_msgs::TransformStamped& t : msg->transforms) {
        if (t.header.frame_id != "mav/odom") {
          r.tf.push_back({t});  // a moving mount
          continue;
        }
        const std::optional<common::StampedPose> hull_T_base = truth.at(t.header.stamp.toSec());
        if (!hull_T_base) {
          r.tf.push_back({t});  // beyond the truth's ends
          continue;
        }
        geometry_msgs::TransformStamped h =
            tf2::eigenToTransform(hull_T_base->transform() * tf2::transformToEigen(t).inverse());
        h.header.stamp = t.header.stamp;
        h.header.frame_id = "hull";
        h.child_frame_id = t.header.frame_id;
        r.tf.push_back({h, t});
      }
    } else if (m.getTopic() == "/mav/camera/image_raw") {
      r.images.push_back(*m.instantiate<sensor_msgs::Image>());
    } else if (m.getTopic() == "/mav/camera/camera_info") {
      r.camera_info = *m.instantiate<sensor_msgs::CameraInfo>();
    } else if (m.getTopic() == "/ouster/points") {
      r.sweeps.push_back(*m.instantiate<sensor_msgs::PointCloud2>());
    }
  }
  return r;
}

class ImageFootprintsNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setup_.run(setUpSuite); }
  void SetUp() override { ASSERT_FALSE(setup_.failed()) << setup_.error(); }
  static void setUpSuite() {
    nh_ = new ros::NodeHandle;
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    status_ = new test::DiagnosticsCollector(*nh_, {"image_footprints"});
    markers_ = new MarkerState(*nh_);
    share_ = new Latest<std_msgs::Float64>(*nh_, kNode + "/covered_share");
    coverage_ = new Latest<visualization_msgs::Marker>(*nh_, kNode + "/coverage");
    images_ = new ros::Publisher(nh_->advertise<sensor_msgs::Image>("/mav/camera/image_raw", 10));
    info_ = new ros::Publisher(
        nh_->advertise<sensor_msgs::CameraInfo>("/mav/camera/camera_info", 1, true));
    reports_ =
        new ros::Publisher(nh_->advertise<hull_modelling::DefectReport>("/mav/defect_reports", 10));
    mesh_ = new ros::Publisher(nh_->advertise<shape_msgs::Mesh>("/tsdf_mapper/mesh", 1, true));
    points_ = new ros::Publisher(nh_->advertise<sensor_msgs::PointCloud2>("/ouster/points", 2));
    tf_ = new tf2_ros::TransformBroadcaster;
    static_tf_ = new tf2_ros::StaticTransformBroadcaster;

    // From 40 s into the mission: the MAV slows to its look at the reference
    // marker, 3.3 m from the ship's side, holds there and moves on; 5 images a second.
    dir_ = new TempDir;
    config_ = new sim::SurveyConfig;
    sim::SurveyConfig& c = *config_;
    c.world = "hull";
    c.scenario = "mav";
    c.skip = 40.0;
    c.duration = 8.0;
    c.lidar.rows = 32;
    c.lidar.columns = 512;
    c.mav_camera_rate = 5.0;
    c.motion = sim::VesselMotionConfig();
    c.motion.stopWaves();
    c.motion.tide_amplitude = 0.0;
    conversions::SurveyWriteOptions o;
    o.quiet = true;
    o.cloud_spacing = 5.0;
    const conversions::SurveyWriteResult written = conversions::writeSurvey(c, dir_->path(), o);
    replay_ = new Replay(readSurvey(written.bag_path, dir_->file("ground_truth/mav.tum")));
    static_tf_->sendTransform(replay_->statics);

    ros::service::waitForService(kNode + "/save", ros::Duration(30.0));
    test::waitFor(
        [] {
          return images_->getNumSubscribers() > 0 && info_->getNumSubscribers() > 0 &&
                 reports_->getNumSubscribers() > 0 && mesh_->getNumSubscribers() > 0 &&
                 points_->getNumSubscribers() > 0 && markers_->connected() && share_->connected();
        },
        30.0);
  }
  static void TearDownTestSuite() {
    spinner_->stop();
    delete replay_;
    delete config_;
    delete dir_;
    delete static_tf_;
    delete tf_;
    delete points_;
    delete mesh_;
    delete reports_;
    delete info_;
    delete images_;
    delete coverage_;
    delete share_;
    delete markers_;
    delete status_;
    delete spinner_;
    delete nh_;
  }

  static test::DiagnosticValues status() { return status_->latest("image_footprints"); }
  /// Waits until counter `key` reaches `value`; the status then.
  static test::DiagnosticValues waitFor(const std::string& key, size_t value) {
    test::waitFor([&] { return status().count(key) >= value; }, 10.0);
    return status();
  }

  static void publishTfUntil(double until) {
    while (next_tf_ < replay_->tf.size() &&
           replay_->tf[next_tf_].front().header.stamp.toSec() <= until) {
      tf_->sendTransform(replay_->tf[next_tf_++]);
    }
  }

  /// Publishes the tf up to just after the image, the image, and waits until it is handled.
  static test::DiagnosticValues publish(const sensor_msgs::Image& image, bool tf = true) {
    if (tf) publishTfUntil(image.header.stamp.toSec() + 0.15);
    ros::WallDuration(0.02).sleep();
    const size_t received = status().count("received");
    images_->publish(image);
    return waitFor("received", received + 1);
  }

  static void report(size_t image, float score, const std::string& label) {
    hull_modelling::DefectReport r;
    r.header = replay_->images[image].header;
    r.score = score;
    r.label = label;
    const size_t reports = status().count("reports");
    reports_->publish(r);
    waitFor("reports", reports + 1);
  }

  /// Publishes a sweep (with tf up to just after it) and waits until it is placed.
  static void publishSweep(const sensor_msgs::PointCloud2& sweep) {
    publishTfUntil(sweep.header.stamp.toSec() + 0.15);
    ros::WallDuration(0.02).sleep();
    const size_t sweeps = status().count("sweeps");
    points_->publish(sweep);
    waitFor("sweeps", sweeps + 1);
  }

  static hull_modelling::test::SuiteSetup setup_;
  static ros::NodeHandle* nh_;
  static ros::AsyncSpinner* spinner_;
  static test::DiagnosticsCollector* status_;
  static MarkerState* markers_;
  static Latest<std_msgs::Float64>* share_;
  static Latest<visualization_msgs::Marker>* coverage_;
  static ros::Publisher *images_, *info_, *reports_, *mesh_, *points_;
  static tf2_ros::TransformBroadcaster* tf_;
  static tf2_ros::StaticTransformBroadcaster* static_tf_;
  static TempDir* dir_;
  static sim::SurveyConfig* config_;
  static Replay* replay_;
  static size_t next_tf_;
};

hull_modelling::test::SuiteSetup ImageFootprintsNode::setup_;
ros::NodeHandle* ImageFootprintsNode::nh_ = nullptr;
ros::AsyncSpinner* ImageFootprintsNode::spinner_ = nullptr;
test::DiagnosticsCollector* ImageFootprintsNode::status_ = nullptr;
MarkerState* ImageFootprintsNode::markers_ = nullptr;
Latest<std_msgs::Float64>* ImageFootprintsNode::share_ = nullptr;
Latest<visualization_msgs::Marker>* ImageFootprintsNode::coverage_ = nullptr;
ros::Publisher* ImageFootprintsNode::images_ = nullptr;
ros::Publisher* ImageFootprintsNode::info_ = nullptr;
ros::Publisher* ImageFootprintsNode::reports_ = nullptr;
ros::Publisher* ImageFootprintsNode::mesh_ = nullptr;
ros::Publisher* ImageFootprintsNode::points_ = nullptr;
tf2_ros::TransformBroadcaster* ImageFootprintsNode::tf_ = nullptr;
tf2_ros::StaticTransformBroadcaster* ImageFootprintsNode::static_tf_ = nullptr;
TempDir* ImageFootprintsNode::dir_ = nullptr;
sim::SurveyConfig* ImageFootprintsNode::config_ = nullptr;
Replay* ImageFootprintsNode::replay_ = nullptr;
size_t ImageFootprintsNode::next_tf_ = 0;

// The images of the replay that get a footprint: image 0 (one in every 10) on
// LiDAR, before the mesh; 20 and 30 on the mesh; 13, not one of every 10, kept
// by its report. Image 10 (one in every 10) finds no LiDAR point.
const size_t kNamed = 13, kMarked = 20;

}  // namespace

// The tests run in this order and share the node's state.

TEST_F(ImageFootprintsNode, TheConfigFileGivesEveryCoreParameterItsDefault) {
  frames::FootprintConfig footprints;
  frames::CoverageConfig coverage;
  std::vector<conversions::CoreParameter> params = conversions::footprintParameters(&footprints);
  for (const conversions::CoreParameter& p : conversions::coverageParameters(&coverage)) {
    params.push_back(p);
  }
  ASSERT_EQ(params.size(), 14u);
  test::expectParametersAtDefaults(kNode, params);
  // The node's own (diagnostic_period and coverage_period are set by the .test file).
  nodes::ImageFootprintsNodeConfig d;
  test::expectParametersAtDefaults(kNode, {{"world_frame", &d.world_frame, ""},
                                           {"mesh_file", &d.mesh_file, ""},
                                           {"tf_timeout", &d.tf_timeout, ""},
                                           {"max_sweep_age", &d.max_sweep_age, ""},
                                           {"marker_size", &d.marker_size, ""},
                                           {"save_directory", &d.save_directory, ""},
                                           {"warning_period", &d.warning_period, ""}});
}

TEST_F(ImageFootprintsNode, ImagesWithoutCameraInfoOrTfOrLidarPointsAreSkippedAndCounted) {
  ASSERT_GE(replay_->images.size(), 40u);
  ASSERT_FALSE(replay_->sweeps.empty());
  for (size_t i = 0; i < 3; ++i) publish(replay_->images[i]);
  test::DiagnosticValues s = status();
  EXPECT_EQ(s.count("received"), 3u);
  EXPECT_EQ(s.count("skipped_no_camera_info"), 3u);

  info_->publish(replay_->camera_info);
  ros::WallDuration(0.5).sleep();
  sensor_msgs::Image future = replay_->images[2];
  future.header.stamp += ros::Duration(100.0);
  s = publish(future, false);
  EXPECT_EQ(s.count("skipped_no_tf"), 1u);
  EXPECT_NE(s.values["last_skip"].find("no transform hull <- 'mav/camera_optical'"),
            std::string::npos)
      << s.values["last_skip"];
  EXPECT_EQ(s.count("footprints"), 0u);

  // Without a mesh: image 0 on the sweep closest to it; 1 to 9 are not kept;
  // image 10 (kept) finds only an empty sweep.
  const double t0 = replay_->images[0].header.stamp.toSec();
  size_t closest = 0;
  for (size_t i = 0; i < replay_->sweeps.size(); ++i) {
    if (std::abs(replay_->sweeps[i].header.stamp.toSec() - t0) <
        std::abs(replay_->sweeps[closest].header.stamp.toSec() - t0)) {
      closest = i;
    }
  }
  publishSweep(replay_->sweeps[closest]);
  s = publish(replay_->images[0]);
  EXPECT_EQ(s.count("footprints"), 1u);
  EXPECT_EQ(s.count("with_lidar"), 1u);
  for (size_t i = 1; i < 10; ++i) publish(replay_->images[i]);
  sensor_msgs::PointCloud2 empty = replay_->sweeps[closest];
  empty.header.stamp = replay_->images[10].header.stamp;
  empty.width = 0;
  empty.row_step = 0;
  empty.data.clear();
  publishSweep(empty);
  s = publish(replay_->images[10]);
  EXPECT_EQ(s.count("skipped_no_lidar_points"), 1u);
  EXPECT_EQ(s.count("footprints"), 1u);
  EXPECT_EQ(s.count("received"), 15u);
}

TEST_F(ImageFootprintsNode, PlacesTheImagesOnTheMeshAndMarksTheReportedDefects) {
  const common::TriangleMesh truth = common::readPly(dir_->file("ground_truth/mesh.ply"));
  mesh_->publish(conversions::toShapeMsg(truth));
  waitFor("mesh_triangles", truth.triangles.size());
  ASSERT_EQ(status().count("mesh_triangles"), truth.triangles.size());
  for (size_t i = 11; i < 40; ++i) {  // 40 would be kept too
    publish(replay_->images[i]);
    if (i == kNamed + 1) report(kNamed, 0.8f, "corrosion");
    if (i == kMarked + 1) report(kMarked, 0.6f, "crack");
  }
  const test::DiagnosticValues s = status();
  EXPECT_EQ(s.count("footprints"), 4u);
  EXPECT_EQ(s.count("with_mesh"), 3u);
  EXPECT_EQ(s.count("defects"), 2u);
  EXPECT_EQ(s.count("selected_by_report"), 1u);
  EXPECT_EQ(s.count("skipped_mesh_missed"), 0u);

  ASSERT_TRUE(test::waitFor([] { return markers_->count("hits") == 4; }, 10.0));
  ASSERT_TRUE(test::waitFor([] { return markers_->count("labels") == 2; }, 10.0));
  const auto markers = markers_->markers();
  for (const size_t i : {size_t{0}, kNamed, kMarked, size_t{30}}) {
    const auto hit = markers.find({"hits", static_cast<int>(i)});
    ASSERT_NE(hit, markers.end()) << i;
    EXPECT_EQ(hit->second.header.frame_id, "hull");
    EXPECT_EQ(hit->second.type, visualization_msgs::Marker::SPHERE);
    const bool defect = i == kNamed || i == kMarked;
    EXPECT_EQ(hit->second.color.r, 1.0f) << i;
    EXPECT_EQ(hit->second.color.g, defect ? 0.0f : 1.0f) << i;
    const auto outline = markers.find({"outlines", static_cast<int>(i)});
    ASSERT_NE(outline, markers.end()) << i;
    EXPECT_EQ(outline->second.type, visualization_msgs::Marker::LINE_STRIP);
    EXPECT_EQ(outline->second.points.size(), 5u) << i;
    const auto label = markers.find({"labels", static_cast<int>(i)});
    ASSERT_EQ(label != markers.end(), defect) << i;
    if (defect) {
      EXPECT_EQ(label->second.type, visualization_msgs::Marker::TEXT_VIEW_FACING);
      EXPECT_EQ(label->second.text, i == kNamed ? "corrosion 0.80" : "crack 0.60");
    }
  }
}

TEST_F(ImageFootprintsNode, SaveWritesTheFootprintsOnTheTrueHullTheImagesAndTheCoverage) {
  // The coverage of the four views, once it has been recomputed after the last.
  ASSERT_TRUE(test::waitFor([] { return share_->count() > 0 && share_->latest().data > 0; }, 10.0));
  ros::WallDuration(0.5).sleep();  // coverage_period 0.2 s: one more, had any been missing
  const double share = share_->latest().data;
  const visualization_msgs::Marker coverage = coverage_->latest();
  EXPECT_EQ(coverage.type, visualization_msgs::Marker::TRIANGLE_LIST);
  EXPECT_EQ(coverage.header.frame_id, "hull");
  ASSERT_EQ(coverage.colors.size(), coverage.points.size());
  ASSERT_FALSE(coverage.colors.empty());
  EXPECT_EQ(coverage.colors[0].a, 1.0f);  // opaque
  size_t grey = 0;                        // unseen
  for (const std_msgs::ColorRGBA& c : coverage.colors) grey += c.r == c.g && c.g == c.b;
  EXPECT_GT(grey, 0u);
  EXPECT_LT(grey, coverage.colors.size());

  TempDir out;
  SaveFile srv;
  srv.request.path = out.file("run1");
  ASSERT_TRUE(ros::service::call(kNode + "/save", srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  const std::vector<frames::Footprint> footprints =
      frames::readFootprintsCsv(out.file("run1/footprints.csv"));
  ASSERT_EQ(footprints.size(), 4u);

  const sim::World world = sim::makeWorld(*config_);
  sim::RayCaster caster(world);
  caster.setState(world.earth_T_hull, world.water_level);
  double worst[2] = {0, 0};  // mesh, LiDAR
  for (const frames::Footprint& f : footprints) {
    const Eigen::Vector3d o = world.earth_T_hull * f.camera_position;
    const Eigen::Vector3d d =
        world.earth_T_hull.linear() * (f.camera_orientation * Eigen::Vector3d::UnitZ());
    const sim::RayHit truth = caster.cast(o, d, 0.05, 100.0, sim::WaterMode::kStop);
    ASSERT_TRUE(truth.hit);
    const Eigen::Vector3d true_hit = world.earth_T_hull.inverse() * (o + truth.distance * d);
    const double error = (f.hit - true_hit).norm();
    EXPECT_LT(error, 0.10) << f.stamp << " distance " << f.distance << " true " << truth.distance
                           << " lidar points " << f.lidar_points << " hit " << f.hit.transpose()
                           << " true " << true_hit.transpose() << " incidence " << f.incidence;
    const bool lidar = f.source == frames::HitSource::kLidar;
    worst[lidar] = std::max(worst[lidar], error);
    const bool named = std::abs(f.stamp - replay_->images[kNamed].header.stamp.toSec()) < 1e-6;
    const bool marked = std::abs(f.stamp - replay_->images[kMarked].header.stamp.toSec()) < 1e-6;
    EXPECT_EQ(lidar, std::abs(f.stamp - replay_->images[0].header.stamp.toSec()) < 1e-6);
    EXPECT_EQ(f.defect, named || marked) << f.stamp;
    EXPECT_EQ(f.selected_by_report, named) << f.stamp;
    if (named) {
      EXPECT_EQ(f.label, "corrosion");
    } else if (marked) {
      EXPECT_EQ(f.label, "crack");
    }
    const cv::Mat png = cv::imread(out.file("run1/" + f.image_file), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(png.cols, static_cast<int>(replay_->camera_info.width)) << f.image_file;
    EXPECT_EQ(png.rows, static_cast<int>(replay_->camera_info.height)) << f.image_file;
  }
  size_t pngs = 0;
  for (const auto& e : std::filesystem::directory_iterator(out.file("run1/images"))) {
    pngs += e.path().extension() == ".png";
  }
  EXPECT_EQ(pngs, 4u);
  const std::string json = test::readText(out.file("run1/footprints.json"));
  EXPECT_NE(json.find("\"footprints\": 4"), std::string::npos);

  const std::string cj = test::readText(out.file("run1/coverage.json"));
  const double saved_share = test::jsonNumber(cj, "covered_share");
  EXPECT_NEAR(saved_share, share, 1e-6);
  EXPECT_GT(share, 0.0);
  EXPECT_LT(share, 1.0);
  const common::TriangleMesh truth = common::readPly(dir_->file("ground_truth/mesh.ply"));
  const common::TriangleMesh ply = common::readPly(out.file("run1/coverage.ply"));
  EXPECT_EQ(ply.triangles.size(), truth.triangles.size());
  EXPECT_EQ(coverage.points.size(), 3 * truth.triangles.size());
  std::printf(
      "footprints: 4 saved; worst hit error %.3f mm on the mesh, %.1f mm on LiDAR; covered share "
      "%.6f (topic) %.6f (coverage.json); %s\n",
      1e3 * worst[0], 1e3 * worst[1], share, saved_share, srv.response.message.c_str());

  SaveFile none;
  ASSERT_TRUE(ros::service::call(kNode + "/save", none));
  EXPECT_FALSE(none.response.success);
  EXPECT_EQ(none.response.message, "no path given");
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_image_footprints_node");
  return RUN_ALL_TESTS();
}
