// Drives the sonar_mapper node (started by sonar_mapper.test) with a simulated
// AUV survey of the ship, replayed ping by ping with its tf, and checks the
// published map against the true hull, the services, the counting of bad pings
// and that a fast ping stream never queues up.
//
// The bag's /tf holds the drifting odometry auv/odom -> auv/base_link; the
// replay adds hull -> auv/odom from the ground truth (what the marker alignment
// publishes), so that the node maps in `hull` and its map must lie on the hull.

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <octomap/OcTree.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/Float64.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <hull_modelling/ProjectedSonarImage.h>
#include <hull_modelling/SaveFile.h>
#include <hull_modelling/SonarImageData.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/mesh/colour.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/ros/sonar_parameters.h"
#include "hull_modelling/ros/survey_writer.h"
#include "ros_test_support.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::Latest;
using hull_modelling::test::TempDir;
using Image = hull_modelling::ProjectedSonarImage;

namespace {

const std::string kNode = "/sonar_mapper";

/// The node's status on /diagnostics: level, message and values, newest last.
struct Status {
  int level = -1;
  std::string message;
  std::map<std::string, std::string> values;
  size_t count(const std::string& key) const {
    const auto it = values.find(key);
    return it == values.end() ? 0 : std::stoul(it->second);
  }
  double number(const std::string& key) const {
    const auto it = values.find(key);
    return it == values.end() ? std::nan("") : std::stod(it->second);
  }
};

Status toStatus(const diagnostic_msgs::DiagnosticArray& a) {
  Status s;
  for (const diagnostic_msgs::DiagnosticStatus& d : a.status) {
    if (d.name != "sonar_mapper: mapping") continue;
    s.level = d.level;
    s.message = d.message;
    for (const diagnostic_msgs::KeyValue& kv : d.values) s.values[kv.key] = kv.value;
  }
  return s;
}

/// The simulated survey as the replay needs it.
struct Replay {
  std::vector<geometry_msgs::TransformStamped> statics;
  std::vector<geometry_msgs::TransformStamped> odom;    ///< auv/odom -> auv/base_link
  std::vector<geometry_msgs::TransformStamped> hull;    ///< hull -> auv/odom, at the same stamps
  std::vector<geometry_msgs::TransformStamped> mounts;  ///< auv/base_link -> auv/sonar_tilt
  std::vector<Image> pings;
  std::string truth_path;  ///< the ship's mesh, in `hull`
};

Replay readSurvey(const std::string& dir, const std::string& bag_path) {
  Replay r;
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  std::map<ros::Time, Eigen::Isometry3d> truth;
  for (const rosbag::MessageInstance& m :
       rosbag::View(bag, rosbag::TopicQuery("/auv/ground_truth/pose"))) {
    const auto p = m.instantiate<geometry_msgs::PoseStamped>();
    tf2::fromMsg(p->pose, truth[p->header.stamp]);
  }
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (m.getTopic() == "/tf_static") {
      r.statics = m.instantiate<tf2_msgs::TFMessage>()->transforms;
    } else if (m.getTopic() == "/tf") {
      const tf2_msgs::TFMessage::ConstPtr msg = m.instantiate<tf2_msgs::TFMessage>();
      for (const geometry_msgs::TransformStamped& t : msg->transforms) {
        if (t.header.frame_id != "auv/odom") {
          r.mounts.push_back(t);  // the tilt unit, which the sonar rides
          continue;
        }
        // The truth at the same stamp (up to the rounding of either).
        const auto hull_T_base = truth.lower_bound(t.header.stamp - ros::Duration(1e-4));
        if (hull_T_base == truth.end() ||
            std::abs((hull_T_base->first - t.header.stamp).toSec()) > 1e-4) {
          throw std::runtime_error("no ground truth at " + std::to_string(t.header.stamp.toSec()));
        }
        geometry_msgs::TransformStamped h =
            tf2::eigenToTransform(hull_T_base->second * tf2::transformToEigen(t).inverse());
        h.header.stamp = t.header.stamp;
        h.header.frame_id = "hull";
        h.child_frame_id = t.header.frame_id;
        r.odom.push_back(t);
        r.hull.push_back(h);
      }
    } else if (m.getTopic() == "/auv/sonar/image") {
      r.pings.push_back(*m.instantiate<Image>());
    }
  }
  r.truth_path = dir + "/ground_truth/mesh.ply";
  return r;
}

/// The share of `points` within `tolerance` of the true hull.
double shareWithin(const mesh::ClosestPointQuery& truth, const std::vector<Eigen::Vector3f>& points,
                   double tolerance) {
  if (points.empty()) return 0.0;
  size_t within = 0;
  for (double d : truth.distances(points, 1.0, 1)) within += d <= tolerance;
  return static_cast<double>(within) / static_cast<double>(points.size());
}

std::vector<Eigen::Vector3f> markerPoints(const visualization_msgs::MarkerArray& a) {
  std::vector<Eigen::Vector3f> v;
  for (const visualization_msgs::Marker& m : a.markers) {
    for (const geometry_msgs::Point& p : m.points) v.emplace_back(p.x, p.y, p.z);
  }
  return v;
}

class SonarMapperNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setup_.run(setUpSuite); }
  void SetUp() override { ASSERT_FALSE(setup_.failed()) << setup_.error(); }
  static void setUpSuite() {
    nh_ = new ros::NodeHandle;
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    status_ = new Latest<diagnostic_msgs::DiagnosticArray>(*nh_, "/diagnostics");
    cloud_ = new Latest<sensor_msgs::PointCloud2>(*nh_, kNode + "/cloud");
    markers_ = new Latest<visualization_msgs::MarkerArray>(*nh_, kNode + "/map_markers");
    coverage_ = new Latest<std_msgs::Float64>(*nh_, kNode + "/coverage");
    tf_buffer_ = new tf2_ros::Buffer;
    tf_listener_ = new tf2_ros::TransformListener(*tf_buffer_);
    pings_ = new ros::Publisher(nh_->advertise<Image>("/auv/sonar/image", 1000));
    tf_ = new tf2_ros::TransformBroadcaster;
    static_tf_ = new tf2_ros::StaticTransformBroadcaster;

    // 6 s of the AUV along the ship's submerged starboard side, 1 m from it.
    dir_ = new TempDir;
    sim::SurveyConfig c;
    c.world = "hull";
    c.scenario = "auv";
    c.duration = 6.0;
    c.auv_camera_rate = 0.0;
    conversions::SurveyWriteOptions o;
    o.quiet = true;
    o.cloud_spacing = 2.0;
    const conversions::SurveyWriteResult written = conversions::writeSurvey(c, dir_->path(), o);
    replay_ = new Replay(readSurvey(dir_->path(), written.bag_path));
    truth_ = new mesh::ClosestPointQuery(common::readPly(replay_->truth_path));
    static_tf_->sendTransform(replay_->statics);

    ros::service::waitForService(kNode + "/reset", ros::Duration(30.0));
    test::waitFor(
        [] {
          return pings_->getNumSubscribers() > 0 && status_->connected() && cloud_->connected() &&
                 markers_->connected() && coverage_->connected();
        },
        30.0);
  }
  static void TearDownTestSuite() {
    spinner_->stop();
    delete truth_;
    delete replay_;
    delete dir_;
    delete static_tf_;
    delete tf_;
    delete pings_;
    delete tf_listener_;
    delete tf_buffer_;
    delete coverage_;
    delete markers_;
    delete cloud_;
    delete status_;
    delete spinner_;
    delete nh_;
  }

  static Status status() { return toStatus(status_->latest()); }
  /// Waits until the status satisfies `pred`; the status then (or the last).
  template <typename Pred>
  static Status waitForStatus(Pred pred, double seconds = 10.0) {
    return toStatus(status_->waitUntil(
        [&](const diagnostic_msgs::DiagnosticArray& a) {
          const Status s = toStatus(a);
          return s.level >= 0 && pred(s);
        },
        seconds));
  }
  /// Waits until the node has handled `count` pings.
  static Status waitForHandled(size_t count) {
    return waitForStatus([&](const Status& s) { return s.count("handled") >= count; });
  }

  /// Publishes the odometry and the tilt unit (and, with `hull`, hull -> auv/odom)
  /// up to `until` (s).
  static void publishTfUntil(double until, bool hull) {
    // One message per odometry stamp, with the tilt unit and hull of that
    // stamp: a burst of one message per transform overflows tf's queue.
    for (; next_odom_ < replay_->odom.size() &&
           replay_->odom[next_odom_].header.stamp.toSec() <= until;
         ++next_odom_) {
      const ros::Time stamp = replay_->odom[next_odom_].header.stamp;
      std::vector<geometry_msgs::TransformStamped> batch = {replay_->odom[next_odom_]};
      for (; next_mount_ < replay_->mounts.size() &&
             replay_->mounts[next_mount_].header.stamp <= stamp;
           ++next_mount_) {
        batch.push_back(replay_->mounts[next_mount_]);
      }
      for (; hull && next_hull_ < replay_->hull.size() &&
             replay_->hull[next_hull_].header.stamp <= stamp;
           ++next_hull_) {
        batch.push_back(replay_->hull[next_hull_]);
      }
      tf_->sendTransform(batch);
    }
    // What is left up to `until` (hull for odometry sent before), in one more.
    std::vector<geometry_msgs::TransformStamped> rest;
    for (; next_mount_ < replay_->mounts.size() &&
           replay_->mounts[next_mount_].header.stamp.toSec() <= until;
         ++next_mount_) {
      rest.push_back(replay_->mounts[next_mount_]);
    }
    for (; hull && next_hull_ < replay_->hull.size() &&
           replay_->hull[next_hull_].header.stamp.toSec() <= until;
         ++next_hull_) {
      rest.push_back(replay_->hull[next_hull_]);
    }
    if (!rest.empty()) tf_->sendTransform(rest);
  }

  /// Publishes a ping and waits until the node has handled it; the status then.
  static Status publish(const Image& ping) {
    const size_t handled = status().count("handled");
    pings_->publish(ping);
    return waitForHandled(handled + 1);
  }

  /// Waits for ~cloud and ~map_markers to show the map of the latest status
  /// (the voxel count, in its frame).
  static void waitForMapOutputs(const Status& s) {
    const size_t voxels = s.count("occupied_voxels");
    const std::string frame = s.values.at("map_frame");
    markers_->waitUntil([&](const visualization_msgs::MarkerArray& a) {
      return !a.markers.empty() && a.markers[0].header.frame_id == frame &&
             a.markers[0].points.size() == voxels;
    });
    // ~coverage goes out after ~cloud, which goes out after ~map_markers.
    coverage_->waitUntil([&](const std_msgs::Float64& c) {
      return std::abs(c.data - s.number("coverage_m2")) < 1e-6;
    });
    ros::WallDuration(0.1).sleep();
  }

  static ros::NodeHandle* nh_;
  static ros::AsyncSpinner* spinner_;
  static Latest<diagnostic_msgs::DiagnosticArray>* status_;
  static Latest<sensor_msgs::PointCloud2>* cloud_;
  static Latest<visualization_msgs::MarkerArray>* markers_;
  static Latest<std_msgs::Float64>* coverage_;
  static tf2_ros::Buffer* tf_buffer_;
  static tf2_ros::TransformListener* tf_listener_;
  static ros::Publisher* pings_;
  static tf2_ros::TransformBroadcaster* tf_;
  static tf2_ros::StaticTransformBroadcaster* static_tf_;
  static TempDir* dir_;
  static Replay* replay_;
  static mesh::ClosestPointQuery* truth_;
  static size_t next_odom_, next_hull_, next_mount_;
  static hull_modelling::test::SuiteSetup setup_;
};

ros::NodeHandle* SonarMapperNode::nh_ = nullptr;
ros::AsyncSpinner* SonarMapperNode::spinner_ = nullptr;
Latest<diagnostic_msgs::DiagnosticArray>* SonarMapperNode::status_ = nullptr;
Latest<sensor_msgs::PointCloud2>* SonarMapperNode::cloud_ = nullptr;
Latest<visualization_msgs::MarkerArray>* SonarMapperNode::markers_ = nullptr;
Latest<std_msgs::Float64>* SonarMapperNode::coverage_ = nullptr;
tf2_ros::Buffer* SonarMapperNode::tf_buffer_ = nullptr;
tf2_ros::TransformListener* SonarMapperNode::tf_listener_ = nullptr;
ros::Publisher* SonarMapperNode::pings_ = nullptr;
tf2_ros::TransformBroadcaster* SonarMapperNode::tf_ = nullptr;
tf2_ros::StaticTransformBroadcaster* SonarMapperNode::static_tf_ = nullptr;
TempDir* SonarMapperNode::dir_ = nullptr;
Replay* SonarMapperNode::replay_ = nullptr;
mesh::ClosestPointQuery* SonarMapperNode::truth_ = nullptr;
size_t SonarMapperNode::next_odom_ = 0;
size_t SonarMapperNode::next_hull_ = 0;
size_t SonarMapperNode::next_mount_ = 0;
hull_modelling::test::SuiteSetup SonarMapperNode::setup_;

}  // namespace

// The tests run in this order and share the node's state.

// config/sonar_mapper.yaml, loaded by the launch file, gives every detector and
// map parameter the default of the core's config structs.
TEST_F(SonarMapperNode, TheConfigFileGivesEveryCoreParameterItsDefault) {
  sonar::SonarMapperConfig defaults;
  std::string cfar = sonar::cfarKindName(defaults.detector.cfar.kind);
  const std::vector<conversions::SonarParameter> params =
      conversions::sonarParameters(&defaults, &cfar);
  ASSERT_GE(params.size(), 15u);
  for (const conversions::SonarParameter& p : params) {
    const std::string name = kNode + "/" + p.name;
    if (const auto* s = std::get_if<std::string*>(&p.field)) {
      std::string value;
      ASSERT_TRUE(ros::param::get(name, value)) << name;
      EXPECT_EQ(value, **s) << name;
    } else if (const auto* i = std::get_if<int*>(&p.field)) {
      int value = -12345;
      ASSERT_TRUE(ros::param::get(name, value)) << name << " (an integer)";
      EXPECT_EQ(value, **i) << name;
    } else {
      double value = std::nan("");
      ASSERT_TRUE(ros::param::get(name, value)) << name;
      const double expected = std::visit(
          [](auto* f) -> double {
            if constexpr (std::is_same_v<decltype(f), std::string*>) {
              return 0.0;
            } else {
              return static_cast<double>(*f);
            }
          },
          p.field);
      EXPECT_NEAR(value, expected, 1e-6 * std::max(1.0, std::abs(expected))) << name;
    }
  }
}

// Before anything names `hull` on tf (no marker sighting yet) the map is made in
// the odometry frame, where it lies on the hull seen from the odometry.
TEST_F(SonarMapperNode, MapsInTheOdometryFrameUntilHullExists) {
  ASSERT_GT(pings_->getNumSubscribers(), 0u) << "the node does not subscribe to /auv/sonar/image";
  ASSERT_GE(replay_->pings.size(), 50u);
  const Status before = waitForStatus([](const Status&) { return true; });
  ASSERT_GE(before.level, 0) << "no status from the node on /diagnostics";
  EXPECT_EQ(before.values.at("map_frame"), "");
  const size_t first = 10;  // pings
  publishTfUntil(replay_->pings[first].header.stamp.toSec() + 0.15, false);
  ros::WallDuration(0.3).sleep();
  Status s;
  for (size_t i = 0; i < first; ++i) s = publish(replay_->pings[i]);
  EXPECT_EQ(s.count("handled"), first);
  EXPECT_EQ(s.count("pings_used"), first);
  EXPECT_EQ(s.values.at("map_frame"), "auv/odom");
  EXPECT_EQ(s.count("waiting_for_world_frame"), 0u);
  EXPECT_EQ(s.level, diagnostic_msgs::DiagnosticStatus::WARN) << s.message;
  EXPECT_NE(s.message.find("until hull"), std::string::npos) << s.message;

  // In auv/odom, hull <- auv/odom (the truth) brings the cloud onto the hull.
  const sensor_msgs::PointCloud2 msg = cloud_->waitUntil([](const sensor_msgs::PointCloud2& c) {
    return c.header.frame_id == "auv/odom" && c.width * c.height > 100;
  });
  ASSERT_EQ(msg.header.frame_id, "auv/odom");
  const common::PointCloud cloud = conversions::fromMsg(msg);
  const Eigen::Isometry3d hull_T_odom = tf2::transformToEigen(replay_->hull[next_odom_ - 1]);
  std::vector<Eigen::Vector3f> in_hull;
  for (const Eigen::Vector3f& p : cloud.points) {
    in_hull.push_back((hull_T_odom * p.cast<double>()).cast<float>());
  }
  const double share = shareWithin(*truth_, in_hull, 0.2);
  EXPECT_GE(share, 0.9) << cloud.size() << " points";
}

// Once hull -> auv/odom is on tf the map restarts in hull; the replayed survey
// lies on the true hull.
TEST_F(SonarMapperNode, RestartsInHullAndMapsTheSurveyOnTheTrueHull) {
  const ros::Time first_stamp = replay_->pings.front().header.stamp;
  publishTfUntil(first_stamp.toSec() + 0.15, true);
  test::waitFor([&] { return tf_buffer_->canTransform("hull", "auv/odom", first_stamp); }, 10.0);
  ros::WallDuration(0.3).sleep();
  const size_t handled = status().count("handled");
  Status s;
  for (const Image& ping : replay_->pings) {
    publishTfUntil(ping.header.stamp.toSec() + 0.15, true);
    s = publish(ping);
  }
  publishTfUntil(1e12, true);
  const size_t n = replay_->pings.size();
  EXPECT_EQ(s.count("handled"), handled + n);
  EXPECT_EQ(s.count("map_restarts"), 1u);
  EXPECT_EQ(s.values.at("map_frame"), "hull");
  EXPECT_EQ(s.count("pings_used"), n);  // counted since the restart
  EXPECT_EQ(s.count("skipped_malformed"), 0u);
  EXPECT_EQ(s.count("skipped_no_pose"), 0u);
  EXPECT_EQ(s.count("skipped_busy"), 0u);
  EXPECT_GT(s.count("returns"), n * 100);
  EXPECT_EQ(s.level, diagnostic_msgs::DiagnosticStatus::OK) << s.message;
  EXPECT_EQ(s.message, "mapping");
  EXPECT_GT(s.count("occupied_voxels"), 50u);
  EXPECT_NEAR(s.number("coverage_m2"), 0.01 * s.count("occupied_voxels"), 1e-3);
  EXPECT_GT(s.number("used_rate_hz"), 0.0);

  waitForMapOutputs(s);
  const sensor_msgs::PointCloud2 msg = cloud_->latest();
  ASSERT_EQ(msg.header.frame_id, "hull");
  const common::PointCloud cloud = conversions::fromMsg(msg);
  ASSERT_GT(cloud.size(), 500u);
  const double cloud_share = shareWithin(*truth_, cloud.points, 0.2);
  EXPECT_GE(cloud_share, 0.9);

  const visualization_msgs::MarkerArray markers = markers_->latest();
  ASSERT_EQ(markers.markers.size(), 1u);
  const visualization_msgs::Marker& m = markers.markers[0];
  EXPECT_EQ(m.type, visualization_msgs::Marker::CUBE_LIST);
  EXPECT_EQ(m.action, visualization_msgs::Marker::ADD);
  EXPECT_EQ(m.header.frame_id, "hull");
  EXPECT_EQ(m.points.size(), s.count("occupied_voxels"));
  EXPECT_EQ(m.colors.size(), m.points.size());
  EXPECT_NEAR(m.scale.x, 0.1, 1e-9);
  const double voxel_share = shareWithin(*truth_, markerPoints(markers), 0.1);
  EXPECT_GE(voxel_share, 0.9);
  // Coloured by depth (colour_by: depth): the deepest voxel at the start of the
  // colour map, the shallowest at its end, voxels at one height alike.
  size_t deepest = 0, shallowest = 0;
  for (size_t i = 0; i < m.points.size(); ++i) {
    if (m.points[i].z < m.points[deepest].z) deepest = i;
    if (m.points[i].z > m.points[shallowest].z) shallowest = i;
  }
  ASSERT_GT(m.points[shallowest].z - m.points[deepest].z, 0.15);
  const auto near = [](const std_msgs::ColorRGBA& c, const common::Rgb& rgb) {
    return std::abs(c.r - rgb.r / 255.0) < 0.01 && std::abs(c.g - rgb.g / 255.0) < 0.01 &&
           std::abs(c.b - rgb.b / 255.0) < 0.01;
  };
  EXPECT_TRUE(near(m.colors[deepest], mesh::colourMap(mesh::ColourMap::kTurbo, 0.0)));
  EXPECT_TRUE(near(m.colors[shallowest], mesh::colourMap(mesh::ColourMap::kTurbo, 1.0)));
  for (size_t i = 0; i < m.points.size(); ++i) {
    if (std::abs(m.points[i].z - m.points[deepest].z) < 1e-3) {
      EXPECT_TRUE(near(m.colors[i], mesh::colourMap(mesh::ColourMap::kTurbo, 0.0))) << i;
    }
  }
  EXPECT_NEAR(coverage_->latest().data, s.number("coverage_m2"), 1e-6);
  std::printf(
      "replay: %zu pings, %zu voxels, %.2f m^2; %.1f %% of %zu cloud points within 0.2 m of "
      "the hull, %.1f %% of the voxel centres within 0.1 m\n",
      n, s.count("occupied_voxels"), s.number("coverage_m2"), 100.0 * cloud_share, cloud.size(),
      100.0 * voxel_share);
}

TEST_F(SonarMapperNode, SaveMapWritesALoadableOctomapAndTheCloud) {
  const Status s = status();
  TempDir out;
  SaveFile srv;
  srv.request.path = out.file("maps/run1");  // made when missing
  ASSERT_TRUE(ros::service::call(kNode + "/save_map", srv));
  ASSERT_TRUE(srv.response.success) << srv.response.message;
  octomap::OcTree tree(out.file("maps/run1/inspection_map.bt"));
  EXPECT_NEAR(tree.getResolution(), 0.1, 1e-9);
  std::vector<Eigen::Vector3f> centres;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (tree.isNodeOccupied(*it)) centres.emplace_back(it.getX(), it.getY(), it.getZ());
  }
  EXPECT_EQ(centres.size(), s.count("occupied_voxels"));
  EXPECT_GE(shareWithin(*truth_, centres, 0.1), 0.9);
  const common::TriangleMesh cloud = common::readPly(out.file("maps/run1/sonar_cloud.ply"));
  EXPECT_EQ(cloud.vertices.size(), conversions::fromMsg(cloud_->latest()).size());
  EXPECT_GE(shareWithin(*truth_, cloud.vertices.points, 0.2), 0.9);

  // No path and no save_directory: refused, with the reason.
  SaveFile none;
  ASSERT_TRUE(ros::service::call(kNode + "/save_map", none));
  EXPECT_FALSE(none.response.success);
  EXPECT_EQ(none.response.message, "no path given");
}

// Pings that cannot be used are skipped and counted by the reason, and the node
// goes on with the next good ping.
TEST_F(SonarMapperNode, MalformedPingsAndPingsWithoutTfAreSkippedAndCounted) {
  const Image good = replay_->pings.back();
  const Status before = status();
  std::vector<Image> malformed(5, good);
  malformed[0].image.data.pop_back();  // a data length that disagrees
  malformed[1].image.dtype = 42;       // no such dtype
  malformed[2].beam_directions[17].x = std::numeric_limits<double>::quiet_NaN();
  malformed[3].beam_directions.clear();  // an empty ping
  malformed[3].ranges.clear();
  malformed[3].image.beam_count = 0;
  malformed[3].image.data.clear();
  malformed[4].image.beam_count += 1;  // a beam count that disagrees with the directions
  Status s;
  for (const Image& ping : malformed) s = publish(ping);
  EXPECT_EQ(s.count("skipped_malformed"), before.count("skipped_malformed") + 5);
  EXPECT_EQ(s.count("pings_used"), before.count("pings_used"));
  EXPECT_EQ(s.level, diagnostic_msgs::DiagnosticStatus::WARN);
  EXPECT_NE(s.values.at("last_skip").find("malformed"), std::string::npos)
      << s.values.at("last_skip");

  Image unknown_frame = good, future = good;
  unknown_frame.header.frame_id = "auv/no_such_sonar";
  future.header.stamp += ros::Duration(100.0);
  publish(unknown_frame);
  s = publish(future);
  EXPECT_EQ(s.count("skipped_no_pose"), before.count("skipped_no_pose") + 2);
  EXPECT_NE(s.values.at("last_skip").find("no transform hull <- 'auv/sonar'"), std::string::npos)
      << s.values.at("last_skip");

  // NaN samples decode to 0: a ping without returns, used, not a crash.
  Image nan_samples = good;
  nan_samples.image.dtype = hull_modelling::SonarImageData::DTYPE_FLOAT32;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  nan_samples.image.data.resize(good.image.data.size() * sizeof(float));
  for (size_t i = 0; i < good.image.data.size(); ++i) {
    std::memcpy(&nan_samples.image.data[i * sizeof(float)], &nan, sizeof(float));
  }
  s = publish(nan_samples);
  EXPECT_EQ(s.count("pings_used"), before.count("pings_used") + 1);
  const size_t returns = s.count("returns");
  s = publish(good);
  EXPECT_EQ(s.count("pings_used"), before.count("pings_used") + 2);
  EXPECT_GT(s.count("returns"), returns + 50);
  EXPECT_EQ(s.count("skipped_malformed"), before.count("skipped_malformed") + 5);
}

TEST_F(SonarMapperNode, ResetEmptiesTheMapAndMappingGoesOn) {
  std_srvs::Empty srv;
  ASSERT_TRUE(ros::service::call(kNode + "/reset", srv));
  Status s = waitForStatus([](const Status& st) { return st.count("pings_used") == 0; });
  EXPECT_EQ(s.count("occupied_voxels"), 0u);
  EXPECT_EQ(s.number("coverage_m2"), 0.0);
  const visualization_msgs::MarkerArray markers =
      markers_->waitUntil([](const visualization_msgs::MarkerArray& a) {
        return !a.markers.empty() && a.markers[0].action == visualization_msgs::Marker::DELETE;
      });
  ASSERT_FALSE(markers.markers.empty());
  EXPECT_EQ(markers.markers[0].action, visualization_msgs::Marker::DELETE);
  EXPECT_EQ(cloud_->waitUntil([](const sensor_msgs::PointCloud2& c) { return c.width == 0; }).width,
            0u);
  EXPECT_EQ(coverage_->waitUntil([](const std_msgs::Float64& c) { return c.data == 0.0; }).data,
            0.0);

  for (size_t i = 0; i < 10; ++i) s = publish(replay_->pings[i]);
  EXPECT_EQ(s.count("pings_used"), 10u);
  EXPECT_GT(s.count("occupied_voxels"), 0u);
  EXPECT_EQ(s.values.at("map_frame"), "hull");
}

// A ping that arrives while one is processed is dropped and counted, never
// queued: after a 40 Hz stream and a 400 Hz burst (ten times a fast sonar), the
// node has handled every ping it took within moments of the last. (A burst as
// fast as the test can publish outruns any subscriber queue on a loaded machine:
// those pings are lost by the transport, where no node can count them.)
TEST_F(SonarMapperNode, KeepsUpWithAFastPingStreamAndCountsWhatItDrops) {
  // Publishes `count` pings at `rate` and checks
  // that every one is received and either handled or dropped as busy, within
  // moments of the last; returns the pings used and dropped.
  const auto stream = [&](size_t count, double rate) {
    const Status before = status();
    const ros::WallTime start = ros::WallTime::now();
    ros::WallRate r(rate);
    for (size_t i = 0; i < count; ++i) {
      pings_->publish(replay_->pings[i % replay_->pings.size()]);
      r.sleep();
    }
    const ros::WallTime last = ros::WallTime::now();
    const Status s = waitForStatus([&](const Status& st) {
      return st.count("received") >= before.count("received") + count &&
             st.count("handled") + st.count("skipped_busy") ==
                 st.count("received") - before.count("received") + before.count("handled") +
                     before.count("skipped_busy");
    });
    const double settled = (ros::WallTime::now() - last).toSec();
    const double seconds = (ros::WallTime::now() - start).toSec();
    const size_t used = s.count("pings_used") - before.count("pings_used");
    const size_t busy = s.count("skipped_busy") - before.count("skipped_busy");
    EXPECT_EQ(s.count("received") - before.count("received"), count)
        << "pings lost before the node took them";
    EXPECT_EQ(used + busy, count);
    // The status comes every 50 ms: the last ping handled within 0.5 s of its publication.
    EXPECT_LT(settled, 0.5);
    std::printf(
        "%zu pings at %.0f Hz: %zu used, %zu dropped as busy; all handled %.2f s after the "
        "last, %.0f pings/s used\n",
        count, count / (last - start).toSec(), used, busy, settled, used / seconds);
    return used;
  };
  EXPECT_GE(stream(120, 40.0), 108u) << "more than 10 % of a 40 Hz stream dropped";
  stream(400, 400.0);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_sonar_mapper_node");
  return RUN_ALL_TESTS();
}
