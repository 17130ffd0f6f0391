// Drives the tsdf_mapper node (started by tsdf_mapper.test) with a simulated MAV
// bag of the tank, replayed sweep by sweep with its tf, and checks the mesh
// against the true structure, the services and the counting of bad sweeps.
//
// The bag's /tf holds the drifting odometry mav/odom -> mav/base_link; the
// replay adds hull -> mav/odom from the ground truth (what the marker alignment
// publishes), so the node maps in `hull` and its mesh must lie on the truth.

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <shape_msgs/Mesh.h>
#include <std_srvs/Empty.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/ros/survey_writer.h"
#include "hull_modelling/sim/world.h"
#include "hull_modelling/tsdf/io.h"
#include "hull_modelling/tsdf/mesher.h"
#include "ros_test_support.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::Latest;
using hull_modelling::test::TempDir;

namespace {

const std::string kNode = "/tsdf_mapper";
using Counters = std::map<std::string, size_t>;

/// The node's counters from /diagnostics, newest last.
class StatusCollector {
 public:
  explicit StatusCollector(ros::NodeHandle& nh) {
    sub_ = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 100, [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& a) {
          for (const diagnostic_msgs::DiagnosticStatus& s : a->status) {
            if (s.name != kNode + ": mapping") continue;
            Counters c;
            for (const diagnostic_msgs::KeyValue& kv : s.values) c[kv.key] = std::stoul(kv.value);
            std::lock_guard<std::mutex> lock(mutex_);
            latest_ = c;
            ++count_;
            cv_.notify_all();
          }
        });
  }
  bool connected() const { return sub_.getNumPublishers() > 0; }
  Counters latest() {
    std::lock_guard<std::mutex> lock(mutex_);
    return latest_;
  }
  /// Status messages received so far.
  size_t count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }
  /// Waits for more than `count` messages; the counters then (or the last).
  Counters waitForMoreThan(size_t count, double seconds = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return count_ > count; });
    return latest_;
  }
  /// Waits until counter `key` reaches `value`; returns the counters then (or the last).
  Counters waitFor(const std::string& key, size_t value, double seconds = 10.0) {
    return waitUntil([&](const Counters& c) { return c.count(key) && c.at(key) >= value; },
                     seconds);
  }
  /// Waits until `pred(counters)`; returns the counters then (or the last).
  template <typename Pred>
  Counters waitUntil(Pred pred, double seconds = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return pred(latest_); });
    return latest_;
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  Counters latest_;
  size_t count_ = 0;
};

/// The markers rviz would show: MarkerArrays applied in order as rviz's marker
/// display does (ADD by ns and id, DELETE by ns and id, DELETEALL: every marker).
class MarkerState {
 public:
  explicit MarkerState(ros::NodeHandle& nh) {
    sub_ = nh.subscribe<visualization_msgs::MarkerArray>(
        kNode + "/mesh_markers", 1000, [this](const visualization_msgs::MarkerArray::ConstPtr& a) {
          std::lock_guard<std::mutex> lock(mutex_);
          for (const visualization_msgs::Marker& m : a->markers) {
            if (m.action == visualization_msgs::Marker::DELETEALL) {
              markers_.clear();
              ++delete_alls_;
              last_delete_all_ = m;
            } else if (m.action == visualization_msgs::Marker::DELETE) {
              if (m.ns != kNs) ++foreign_;
              markers_.erase(m.id);
              deleted_.push_back(m.id);
            } else {
              if (m.ns != kNs) ++foreign_;
              markers_[m.id] = m;
            }
          }
          ++arrays_;
          cv_.notify_all();
        });
  }
  static constexpr const char* kNs = "tsdf_mesh";
  bool connected() const { return sub_.getNumPublishers() > 0; }
  std::map<int, visualization_msgs::Marker> markers() {
    std::lock_guard<std::mutex> lock(mutex_);
    return markers_;
  }
  size_t arrays() {
    std::lock_guard<std::mutex> lock(mutex_);
    return arrays_;
  }
  size_t deleteAlls() {
    std::lock_guard<std::mutex> lock(mutex_);
    return delete_alls_;
  }
  visualization_msgs::Marker lastDeleteAll() {
    std::lock_guard<std::mutex> lock(mutex_);
    return last_delete_all_;
  }
  /// Ids of the DELETE markers, in order of arrival.
  std::vector<int> deleted() {
    std::lock_guard<std::mutex> lock(mutex_);
    return deleted_;
  }
  /// ADD or DELETE markers in another namespace than kNs (the state would not
  /// match rviz's, which keys by namespace too).
  size_t foreign() {
    std::lock_guard<std::mutex> lock(mutex_);
    return foreign_;
  }
  /// Waits until `pred(markers)`; false on timeout.
  template <typename Pred>
  bool waitUntil(Pred pred, double seconds = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                        [&] { return pred(markers_); });
  }
  size_t triangles() {
    std::lock_guard<std::mutex> lock(mutex_);
    size_t n = 0;
    for (const auto& m : markers_) n += m.second.points.size() / 3;
    return n;
  }
  /// Waits until more than `count` arrays have arrived.
  bool waitForMoreThan(size_t count, double seconds = 10.0) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                        [&] { return arrays_ > count; });
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<int, visualization_msgs::Marker> markers_;
  size_t arrays_ = 0, delete_alls_ = 0, foreign_ = 0;
  visualization_msgs::Marker last_delete_all_;
  std::vector<int> deleted_;
};

/// The simulated survey as the replay needs it.
struct Replay {
  std::vector<geometry_msgs::TransformStamped> statics;
  /// hull -> mav/odom and mav/odom -> mav/base_link, one pair per odometry stamp.
  std::vector<std::vector<geometry_msgs::TransformStamped>> tf;
  std::vector<sensor_msgs::PointCloud2> sweeps;
  std::map<ros::Time, Eigen::Isometry3d> truth_poses;  ///< hull_T_base
  common::TriangleMesh truth;                          ///< structure and ground, in `hull`
  common::TriangleMesh structure;                      ///< the tank alone
};

Replay readSurvey(const std::string& bag_path, const sim::SurveyConfig& config) {
  Replay r;
  rosbag::Bag bag(bag_path, rosbag::bagmode::Read);
  std::map<ros::Time, Eigen::Isometry3d> truth;
  for (const rosbag::MessageInstance& m :
       rosbag::View(bag, rosbag::TopicQuery("/mav/ground_truth/pose"))) {
    const auto p = m.instantiate<geometry_msgs::PoseStamped>();
    Eigen::Isometry3d hull_T_base;
    tf2::fromMsg(p->pose, hull_T_base);
    truth[p->header.stamp] = hull_T_base;
  }
  r.truth_poses = truth;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (m.getTopic() == "/tf_static") {
      r.statics = m.instantiate<tf2_msgs::TFMessage>()->transforms;
    } else if (m.getTopic() == "/tf") {
      const auto msg = m.instantiate<tf2_msgs::TFMessage>();
      for (const geometry_msgs::TransformStamped& t : msg->transforms) {
        const Eigen::Isometry3d odom_T_base = tf2::transformToEigen(t);
        const auto hull_T_base = truth.find(t.header.stamp);
        if (hull_T_base == truth.end()) {
          throw std::runtime_error("no ground truth at " + std::to_string(t.header.stamp.toSec()) +
                                   " (" + std::to_string(truth.size()) + " poses)");
        }
        geometry_msgs::TransformStamped hull_odom =
            tf2::eigenToTransform(hull_T_base->second * odom_T_base.inverse());
        hull_odom.header.stamp = t.header.stamp;
        hull_odom.header.frame_id = "hull";
        hull_odom.child_frame_id = t.header.frame_id;
        r.tf.push_back({hull_odom, t});
      }
    } else if (m.getTopic() == "/ouster/points") {
      r.sweeps.push_back(*m.instantiate<sensor_msgs::PointCloud2>());
    }
  }
  const sim::World world = sim::makeWorld(config);
  r.structure = world.structure.mesh;
  r.truth = world.structure.mesh;
  const Eigen::Isometry3d hull_T_earth = world.earth_T_hull.inverse();
  const int offset = static_cast<int>(r.truth.vertices.size());
  const common::TriangleMesh& ground = world.surroundings.mesh;
  for (const Eigen::Vector3f& p : ground.vertices.points) {
    r.truth.vertices.points.push_back((hull_T_earth * p.cast<double>()).cast<float>());
  }
  r.truth.vertices.width = static_cast<uint32_t>(r.truth.vertices.points.size());
  r.truth.vertices.normals.clear();
  r.truth.vertices.colors.clear();
  r.truth.vertices.scalars.clear();
  for (const Eigen::Vector3i& t : ground.triangles) {
    r.truth.triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  }
  return r;
}

std::vector<Eigen::Vector3f> markerVertices(const std::map<int, visualization_msgs::Marker>& m) {
  std::vector<Eigen::Vector3f> v;
  for (const auto& e : m) {
    for (const geometry_msgs::Point& p : e.second.points) v.emplace_back(p.x, p.y, p.z);
  }
  return v;
}

double quantile(std::vector<double> values, double p) {
  std::sort(values.begin(), values.end());
  return values[static_cast<size_t>(p * (values.size() - 1))];
}

class TsdfMapperNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setup_.run(setUpSuite); }
  void SetUp() override { ASSERT_FALSE(setup_.failed()) << setup_.error(); }
  static void setUpSuite() {
    nh_ = new ros::NodeHandle;
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    status_ = new StatusCollector(*nh_);
    markers_ = new MarkerState(*nh_);
    // ~mesh is subscribed only in the first test, once it has checked that the
    // whole mesh is not built without a subscriber.
    odom_ = new Latest<nav_msgs::Odometry>(*nh_, kNode + "/corrected_odom");
    esdf_ = new Latest<sensor_msgs::PointCloud2>(*nh_, kNode + "/esdf_slice");
    tf_buffer_ = new tf2_ros::Buffer;
    tf_listener_ = new tf2_ros::TransformListener(*tf_buffer_);
    points_ = new ros::Publisher(nh_->advertise<sensor_msgs::PointCloud2>("/ouster/points", 10));
    tf_ = new tf2_ros::TransformBroadcaster;
    static_tf_ = new tf2_ros::StaticTransformBroadcaster;

    // 2 s of the MAV taking off beside the tank, 32 beams.
    dir_ = new TempDir;
    sim::SurveyConfig c;
    c.world = "tank";
    c.scenario = "mav";
    c.duration = 2.0;
    c.seed = 3;
    c.lidar.rows = 32;
    c.lidar.columns = 512;
    c.mav_camera_rate = 0.0;
    conversions::SurveyWriteOptions o;
    o.quiet = true;
    o.cloud_spacing = 5.0;
    const conversions::SurveyWriteResult written = conversions::writeSurvey(c, dir_->path(), o);
    replay_ = new Replay(readSurvey(written.bag_path, c));
    static_tf_->sendTransform(replay_->statics);

    ros::service::waitForService(kNode + "/reset", ros::Duration(30.0));
    test::waitFor(
        [] {
          return points_->getNumSubscribers() > 0 && status_->connected() &&
                 markers_->connected() && odom_->connected() && esdf_->connected();
        },
        30.0);
  }
  static void TearDownTestSuite() {
    spinner_->stop();
    delete replay_;
    delete dir_;
    delete static_tf_;
    delete tf_;
    delete points_;
    delete tf_listener_;
    delete tf_buffer_;
    delete esdf_;
    delete odom_;
    delete mesh_;
    delete markers_;
    delete status_;
    delete spinner_;
    delete nh_;
  }

  /// Publishes the tf of the replay up to `until` (s), from where the last call stopped.
  static void publishTfUntil(double until) {
    while (next_tf_ < replay_->tf.size() &&
           replay_->tf[next_tf_].front().header.stamp.toSec() <= until) {
      tf_->sendTransform(replay_->tf[next_tf_++]);
    }
  }

  /// Publishes a sweep and waits until the node has handled it; its counters then.
  static Counters publish(const sensor_msgs::PointCloud2& sweep) {
    const size_t handled = status_->latest()["handled"];
    points_->publish(sweep);
    return status_->waitFor("handled", handled + 1);
  }

  /// Subscribes to ~mesh and waits for the connection.
  static void subscribeMesh() {
    mesh_ = new Latest<shape_msgs::Mesh>(*nh_, kNode + "/mesh");
    test::waitFor([] { return mesh_->connected(); }, 10.0);
  }

  /// Calls `service` (every service publishes the status before it answers) and
  /// returns the counters published after the call began.
  static Counters statusAfter(const std::function<void()>& service) {
    const size_t before = status_->count();
    service();
    return status_->waitForMoreThan(before);
  }

  static bool call(const std::string& service) {
    std_srvs::Empty srv;
    return ros::service::call(kNode + "/" + service, srv);
  }

  static SaveFile::Response callFile(const std::string& service, const std::string& path) {
    SaveFile srv;
    srv.request.path = path;
    EXPECT_TRUE(ros::service::call(kNode + "/" + service, srv)) << service;
    return srv.response;
  }

  static hull_modelling::test::SuiteSetup setup_;
  static ros::NodeHandle* nh_;
  static ros::AsyncSpinner* spinner_;
  static StatusCollector* status_;
  static MarkerState* markers_;
  static Latest<shape_msgs::Mesh>* mesh_;
  static Latest<nav_msgs::Odometry>* odom_;
  static Latest<sensor_msgs::PointCloud2>* esdf_;
  static tf2_ros::Buffer* tf_buffer_;
  static tf2_ros::TransformListener* tf_listener_;
  static ros::Publisher* points_;
  static tf2_ros::TransformBroadcaster* tf_;
  static tf2_ros::StaticTransformBroadcaster* static_tf_;
  static TempDir* dir_;
  static Replay* replay_;
  static size_t next_tf_;
  static size_t triangles_;  ///< of the mesh after the replay
};

hull_modelling::test::SuiteSetup TsdfMapperNode::setup_;
ros::NodeHandle* TsdfMapperNode::nh_ = nullptr;
ros::AsyncSpinner* TsdfMapperNode::spinner_ = nullptr;
StatusCollector* TsdfMapperNode::status_ = nullptr;
MarkerState* TsdfMapperNode::markers_ = nullptr;
Latest<shape_msgs::Mesh>* TsdfMapperNode::mesh_ = nullptr;
Latest<nav_msgs::Odometry>* TsdfMapperNode::odom_ = nullptr;
Latest<sensor_msgs::PointCloud2>* TsdfMapperNode::esdf_ = nullptr;
tf2_ros::Buffer* TsdfMapperNode::tf_buffer_ = nullptr;
tf2_ros::TransformListener* TsdfMapperNode::tf_listener_ = nullptr;
ros::Publisher* TsdfMapperNode::points_ = nullptr;
tf2_ros::TransformBroadcaster* TsdfMapperNode::tf_ = nullptr;
tf2_ros::StaticTransformBroadcaster* TsdfMapperNode::static_tf_ = nullptr;
TempDir* TsdfMapperNode::dir_ = nullptr;
Replay* TsdfMapperNode::replay_ = nullptr;
size_t TsdfMapperNode::next_tf_ = 0;
size_t TsdfMapperNode::triangles_ = 0;

}  // namespace

// The tests run in this order and share the node's state.

// Before anything names `hull` on tf (no marker sighting yet), sweeps are
// dropped and counted as waiting for the map frame, not as missing transforms,
// and at once: sweeps arriving at 10 Hz are not dropped as busy behind a wait
// for the transform (tf_timeout is 1 s here).
TEST_F(TsdfMapperNode, SweepsBeforeHullExistsAreCountedAsWaitingForIt) {
  // The first sweep three times (the next test starts from it again).
  for (size_t i = 0; i < 3; ++i) {
    points_->publish(replay_->sweeps.front());
    ros::WallDuration(0.1).sleep();
  }
  const Counters c = status_->waitFor("handled", 3);
  EXPECT_EQ(c.at("received"), 3u);
  EXPECT_EQ(c.at("dropped_waiting_for_world_frame"), 3u);
  EXPECT_EQ(c.at("dropped_busy"), 0u);
  EXPECT_EQ(c.at("dropped_no_tf"), 0u);
  EXPECT_EQ(c.at("integrated"), 0u);
}

TEST_F(TsdfMapperNode, MeshesTheReplayedSurveyOnTheTrueStructure) {
  ASSERT_GT(points_->getNumSubscribers(), 0u) << "the node does not subscribe to /ouster/points";
  ASSERT_GE(replay_->sweeps.size(), 15u);
  // The first sweep's sensor stands on the ground, about 1.4 m below the marker
  // (z = 0 of `hull`): with height_threshold -1 counted from there everything
  // is integrated; counted from z = 0 nothing would be.
  size_t sweeps = 0;
  const Counters start = status_->latest();  // the sweeps that waited for hull
  // `hull` first reaches the node's tf listener with the transforms before the
  // first sweep: wait until this process's listener has it, and a little more,
  // so that the first sweep is not dropped as waiting for it.
  const ros::Time first_stamp = replay_->sweeps.front().header.stamp;
  publishTfUntil(first_stamp.toSec() + 0.15);
  test::waitFor([&] { return tf_buffer_->canTransform("hull", "mav/odom", first_stamp); }, 10.0);
  ros::WallDuration(0.3).sleep();
  for (const sensor_msgs::PointCloud2& sweep : replay_->sweeps) {
    publishTfUntil(sweep.header.stamp.toSec() + 0.15);
    const Counters c = publish(sweep);
    ++sweeps;
    ASSERT_EQ(c.at("handled"), start.at("handled") + sweeps);
    EXPECT_EQ(c.at("integrated"), sweeps) << "sweep " << sweeps - 1;
  }
  publishTfUntil(1e12);
  const Counters c = status_->latest();
  EXPECT_EQ(c.at("received"), start.at("received") + sweeps);
  EXPECT_EQ(c.at("dropped_busy"), 0u);
  EXPECT_EQ(c.at("dropped_no_tf"), 0u);
  EXPECT_EQ(c.at("below_height"), 0u);
  EXPECT_GT(c.at("points_integrated"), sweeps * 1000);

  // Nobody subscribes to ~mesh yet: the mesh_period updates bring the markers
  // but never build the whole mesh. ~save_mesh brings the mesh up to date
  // (an incremental update) before the status it publishes.
  {
    TempDir out;
    const Counters unsubscribed = statusAfter([&] {
      const SaveFile::Response r = callFile("save_mesh", out.file("mesh.ply"));
      EXPECT_TRUE(r.success) << r.message;
    });
    ASSERT_TRUE(markers_->waitUntil([](const std::map<int, visualization_msgs::Marker>& m) {
      return !m.empty();
    })) << "no ~mesh_markers";
    EXPECT_GT(unsubscribed.at("triangles"), 1500u);
    EXPECT_EQ(unsubscribed.at("whole_meshes"), 0u);
    // A new subscriber is sent the whole mesh, built for it.
    subscribeMesh();
    ASSERT_TRUE(mesh_->connected());
    const auto first = mesh_->waitForMoreThan(0);
    ASSERT_TRUE(first) << "no ~mesh for a new subscriber";
    EXPECT_EQ(first->triangles.size(), unsubscribed.at("triangles"));
  }

  // generate_mesh publishes the whole mesh (and every block) again.
  const size_t meshes = mesh_->count();
  ASSERT_TRUE(call("generate_mesh"));
  ASSERT_TRUE(mesh_->waitForMoreThan(meshes)) << "no ~mesh after ~generate_mesh";
  // Two whole meshes built: the new subscriber's and this one.
  EXPECT_EQ(status_->waitFor("whole_meshes", 2).at("whole_meshes"), 2u);
  // The service published the whole mesh before it returned, but a periodic
  // update taken before the last sweep may have arrived first: let the topics
  // settle (they deliver in order) and take the latest.
  ros::WallDuration(0.5).sleep();
  const auto whole = mesh_->waitForMoreThan(0);
  const std::map<int, visualization_msgs::Marker> markers = markers_->markers();
  ASSERT_GT(markers.size(), 10u);
  for (const auto& m : markers) {
    EXPECT_EQ(m.second.header.frame_id, "hull");
    EXPECT_EQ(m.second.type, visualization_msgs::Marker::TRIANGLE_LIST);
    EXPECT_EQ(m.second.points.size() % 3, 0u);
  }
  triangles_ = markers_->triangles();
  // The wall band in view from the ground (about 4 m high) and the ground nearby.
  EXPECT_GT(triangles_, 1500u);
  EXPECT_EQ(whole->triangles.size(), triangles_);

  // Every vertex lies on the tank or the ground; many on the tank wall.
  const std::vector<Eigen::Vector3f> vertices = markerVertices(markers);
  const mesh::ClosestPointQuery truth(replay_->truth);
  const std::vector<double> d = truth.distances(vertices, 10.0);
  const double median = quantile(d, 0.5), p95 = quantile(d, 0.95);
  std::printf(
      "mesh: %zu triangles, %zu vertices; distance to the truth: median %.1f mm, 95%% %.1f mm\n",
      triangles_, vertices.size(), 1e3 * median, 1e3 * p95);
  EXPECT_LT(median, 0.03);
  EXPECT_LT(p95, 0.08);
  const mesh::ClosestPointQuery tank(replay_->structure);
  const std::vector<double> to_tank = tank.distances(vertices, 1.0);
  const size_t on_tank =
      std::count_if(to_tank.begin(), to_tank.end(), [](double x) { return x < 0.05; });
  EXPECT_GT(on_tank, vertices.size() / 10) << on_tank << " of " << vertices.size();
}

TEST_F(TsdfMapperNode, CorrectedOdometryFollowsTheTruthOnTopicAndTf) {
  // One corrected pose per integrated sweep, of base_link in `hull`; the replay's
  // tf is the truth, so ICP must leave it (nearly) where it is.
  const Counters c = status_->latest();
  ASSERT_TRUE(odom_->waitForMoreThan(c.at("integrated") - 1));
  EXPECT_EQ(odom_->count(), c.at("integrated"));
  EXPECT_GT(c.at("icp_accepted") + c.at("icp_rejected"), 0u);
  const nav_msgs::Odometry odom = odom_->latest();
  EXPECT_EQ(odom.header.frame_id, "hull");
  EXPECT_EQ(odom.child_frame_id, "mav/base_link");
  EXPECT_EQ(odom.header.stamp, replay_->sweeps.back().header.stamp);
  Eigen::Isometry3d corrected;
  tf2::fromMsg(odom.pose.pose, corrected);
  const Eigen::Isometry3d truth = replay_->truth_poses.at(odom.header.stamp);
  EXPECT_LT((corrected.translation() - truth.translation()).norm(), 0.05);
  EXPECT_LT(Eigen::AngleAxisd(corrected.rotation().transpose() * truth.rotation()).angle(), 0.01);
  std::printf("ICP: %zu accepted, %zu rejected; last corrected pose %.1f mm from the truth\n",
              c.at("icp_accepted"), c.at("icp_rejected"),
              1e3 * (corrected.translation() - truth.translation()).norm());
  std::string error;
  ASSERT_TRUE(tf_buffer_->canTransform("hull", "mav/base_link_corrected", odom.header.stamp,
                                       ros::Duration(5.0), &error))
      << error;
  const Eigen::Isometry3d from_tf = tf2::transformToEigen(
      tf_buffer_->lookupTransform("hull", "mav/base_link_corrected", odom.header.stamp));
  EXPECT_TRUE(from_tf.isApprox(corrected, 1e-6));
}

TEST_F(TsdfMapperNode, GenerateEsdfPublishesASliceWithTheDistanceToTheStructure) {
  const size_t slices = esdf_->count();
  ASSERT_TRUE(call("generate_esdf"));
  const auto msg = esdf_->waitForMoreThan(slices);
  ASSERT_TRUE(msg) << "no ~esdf_slice after ~generate_esdf";
  EXPECT_EQ(msg->header.frame_id, "hull");
  const common::PointCloud slice = conversions::fromMsg(*msg);
  ASSERT_GT(slice.size(), 100u);
  ASSERT_EQ(slice.intensity.size(), slice.size());
  EXPECT_GT(status_->waitFor("esdf_blocks", 1).at("esdf_blocks"), 0u);
  // Voxel centres in the cell at z = 1 m (0.15 m voxels); |distance| near the
  // surface close to the distance to the true structure.
  const mesh::ClosestPointQuery truth(replay_->truth);
  std::vector<double> errors;
  for (size_t i = 0; i < slice.size(); ++i) {
    EXPECT_NEAR(slice.points[i].z(), 1.0, 0.075 + 1e-4) << i;
    const float d = slice.intensity[i];
    if (std::abs(d) > 0.3f) continue;
    const double true_distance = truth.closest(slice.points[i].cast<double>()).distance;
    errors.push_back(std::abs(std::abs(d) - true_distance));
  }
  ASSERT_GT(errors.size(), 20u);
  const double median = quantile(errors, 0.5), p90 = quantile(errors, 0.9);
  std::printf(
      "ESDF slice: %zu voxels, |distance| error near the surface: median %.1f mm, 90%% %.1f mm\n",
      slice.size(), 1e3 * median, 1e3 * p90);
  EXPECT_LT(median, 0.05);
  EXPECT_LT(p90, 0.12);
}

TEST_F(TsdfMapperNode, GenerateMeshRepublishesEveryBlockWithTheSameIds) {
  std::map<int, visualization_msgs::Marker> before = markers_->markers();
  const size_t arrays = markers_->arrays(), delete_alls = markers_->deleteAlls();
  ASSERT_TRUE(call("generate_mesh"));
  ASSERT_TRUE(markers_->waitForMoreThan(arrays));
  EXPECT_EQ(markers_->deleteAlls(), delete_alls + 1);
  const std::map<int, visualization_msgs::Marker> after = markers_->markers();
  ASSERT_EQ(after.size(), before.size());
  for (const auto& m : after) {
    ASSERT_EQ(before.count(m.first), 1u) << "new id " << m.first;
    EXPECT_EQ(before[m.first].points.size(), m.second.points.size()) << m.first;
  }
}

TEST_F(TsdfMapperNode, SaveMeshWritesThePlyOfTheMesh) {
  TempDir out;
  const SaveFile::Response res = callFile("save_mesh", out.file("mesh.ply"));
  ASSERT_TRUE(res.success) << res.message;
  const common::TriangleMesh mesh = common::readPly(out.file("mesh.ply"));
  // Refined by default (refine_saved_mesh): small parts go, small holes close.
  EXPECT_NE(res.message.find("refined"), std::string::npos) << res.message;
  EXPECT_GT(mesh.triangles.size(), triangles_ / 2);
  EXPECT_LT(mesh.triangles.size(), triangles_ + triangles_ / 2);
  EXPECT_EQ(out.list(), std::vector<std::string>{"mesh.ply"});  // no temporary left
  const SaveFile::Response bad = callFile("save_mesh", "/nonexistent_dir/mesh.ply");
  EXPECT_FALSE(bad.success);
  EXPECT_NE(bad.message.find("/nonexistent_dir/mesh.ply"), std::string::npos) << bad.message;
  EXPECT_FALSE(callFile("save_mesh", "").success);
}

TEST_F(TsdfMapperNode, SweepsWithoutTfOrMalformedAreCountedAndSkipped) {
  const Counters before = status_->latest();
  sensor_msgs::PointCloud2 foreign = replay_->sweeps.back();
  foreign.header.frame_id = "elsewhere";
  Counters c = publish(foreign);
  EXPECT_EQ(c.at("dropped_no_tf"), before.at("dropped_no_tf") + 1);
  EXPECT_EQ(c.at("integrated"), before.at("integrated"));

  sensor_msgs::PointCloud2 no_z = replay_->sweeps.back();
  no_z.fields.erase(std::remove_if(no_z.fields.begin(), no_z.fields.end(),
                                   [](const sensor_msgs::PointField& f) { return f.name == "z"; }),
                    no_z.fields.end());
  c = publish(no_z);
  sensor_msgs::PointCloud2 truncated = replay_->sweeps.back();
  truncated.data.resize(truncated.data.size() / 2);
  c = publish(truncated);
  EXPECT_EQ(c.at("skipped_malformed"), before.at("skipped_malformed") + 2);
  EXPECT_EQ(c.at("integrated"), before.at("integrated"));
  EXPECT_EQ(c.at("time_jumps"), 0u);
}

TEST_F(TsdfMapperNode, SaveMapResetAndLoadMapRestoreTheMesh) {
  TempDir out;
  const SaveFile::Response saved = callFile("save_map", out.file("map.tsdf"));
  ASSERT_TRUE(saved.success) << saved.message;
  const tsdf::TsdfLayer layer = tsdf::loadLayer(out.file("map.tsdf"));
  EXPECT_FLOAT_EQ(layer.voxelSize(), 0.15f);  // the default
  EXPECT_GT(layer.blockCount(), 10u);

  // Reset empties the map and removes every block published from rviz: one
  // DELETEALL in the mesh's frame and namespace (rviz's marker display drops
  // all of its markers on it), no DELETE per block needed.
  ASSERT_GT(markers_->markers().size(), 10u);
  const size_t delete_alls = markers_->deleteAlls(), deletes = markers_->deleted().size();
  const size_t meshes = mesh_->count();
  ASSERT_TRUE(call("reset"));
  EXPECT_TRUE(markers_->waitUntil([](const std::map<int, visualization_msgs::Marker>& m) {
    return m.empty();
  })) << markers_->markers().size()
      << " markers left after ~reset";
  EXPECT_EQ(markers_->deleteAlls(), delete_alls + 1);
  const visualization_msgs::Marker all = markers_->lastDeleteAll();
  EXPECT_EQ(all.ns, MarkerState::kNs);
  EXPECT_EQ(all.header.frame_id, "hull");
  EXPECT_EQ(markers_->deleted().size(), deletes);
  EXPECT_EQ(markers_->foreign(), 0u);
  const auto empty = mesh_->waitForMoreThan(meshes);
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->triangles.empty());
  ASSERT_TRUE(callFile("save_map", out.file("empty.tsdf")).success);
  EXPECT_EQ(tsdf::loadLayer(out.file("empty.tsdf")).blockCount(), 0u);

  // Bad files leave the map alone and say why.
  const SaveFile::Response missing = callFile("load_map", out.file("nothing.tsdf"));
  EXPECT_FALSE(missing.success);
  EXPECT_NE(missing.message.find("nothing.tsdf"), std::string::npos) << missing.message;
  test::writeText(out.file("text.tsdf"), "not a map\n");
  EXPECT_FALSE(callFile("load_map", out.file("text.tsdf")).success);
  EXPECT_FALSE(callFile("load_map", "").success);

  // Load brings the saved map and its mesh back.
  const size_t arrays = markers_->arrays();
  const SaveFile::Response loaded = callFile("load_map", out.file("map.tsdf"));
  ASSERT_TRUE(loaded.success) << loaded.message;
  ASSERT_TRUE(markers_->waitForMoreThan(arrays));
  // The markers are the whole mesh of the saved map.
  tsdf::TsdfLayer saved_layer = tsdf::loadLayer(out.file("map.tsdf"));
  tsdf::MeshIntegrator full(&saved_layer, tsdf::MesherConfig::forLidar());  // as the node
  full.update(false);
  EXPECT_EQ(markers_->triangles(), full.triangleCount());
  ASSERT_TRUE(callFile("save_map", out.file("again.tsdf")).success);
  EXPECT_EQ(test::readText(out.file("again.tsdf")), test::readText(out.file("map.tsdf")));
}

TEST_F(TsdfMapperNode, ATimeJumpBackwardsClearsTfAndMappingGoesOn) {
  const Counters before = status_->latest();
  // The bag starts again: the first sweep comes with its tf gone from the node's
  // buffer (cleared on the jump), then the next one with its tf replayed.
  Counters c = publish(replay_->sweeps[0]);
  EXPECT_EQ(c.at("time_jumps"), before.at("time_jumps") + 1);
  EXPECT_EQ(c.at("dropped_no_tf"), before.at("dropped_no_tf") + 1);
  EXPECT_EQ(c.at("integrated"), before.at("integrated"));
  next_tf_ = 0;
  publishTfUntil(replay_->sweeps[1].header.stamp.toSec() + 0.15);
  // The static extrinsic must come back too (latched, to the new listener).
  c = publish(replay_->sweeps[1]);
  EXPECT_EQ(c.at("integrated"), before.at("integrated") + 1);
  EXPECT_EQ(c.at("time_jumps"), before.at("time_jumps") + 1);
}

TEST_F(TsdfMapperNode, ABurstOfSweepsIsDroppedAndCountedNotQueued) {
  publishTfUntil(1e12);
  const Counters before = status_->latest();
  const size_t burst = 10;
  for (size_t i = 2; i < 2 + burst; ++i) points_->publish(replay_->sweeps[i]);
  ros::WallDuration(1.0).sleep();  // the burst arrives
  // Every sweep received is handled or dropped (replaced while waiting), none left.
  // The transport may itself drop part of a burst (publisher and subscriber queues).
  const Counters c = status_->waitUntil([&](const Counters& s) {
    return s.at("received") > before.at("received") && s.at("handled") - before.at("handled") +
                                                               s.at("dropped_busy") -
                                                               before.at("dropped_busy") ==
                                                           s.at("received") - before.at("received");
  });
  const size_t received = c.at("received") - before.at("received");
  EXPECT_GE(received, burst / 2);
  EXPECT_LE(received, burst);
  EXPECT_EQ(
      c.at("handled") - before.at("handled") + c.at("dropped_busy") - before.at("dropped_busy"),
      received);
  EXPECT_GE(c.at("dropped_busy"), before.at("dropped_busy") + 1);
  EXPECT_GE(c.at("integrated"), before.at("integrated") + 1);
  EXPECT_EQ(c.at("integrated") - before.at("integrated"), c.at("handled") - before.at("handled"));
  EXPECT_EQ(c.at("time_jumps"), before.at("time_jumps"));
  std::printf("burst of %zu sweeps: %zu integrated, %zu dropped while busy\n", burst,
              c.at("integrated") - before.at("integrated"),
              c.at("dropped_busy") - before.at("dropped_busy"));
}

namespace {

/// A sweep of `target`'s sensor: one point per direction of a grid (yaw and
/// pitch steps of `step` rad, offset by `offset` steps), all at `range`.
sensor_msgs::PointCloud2 capSweep(double stamp, float range, float offset) {
  const float step = 0.0215f;  // about 0.1 m apart at 4.65 m: denser than the 0.15 m voxels
  common::PointCloud cloud;
  cloud.frame_id = "test_target_sensor";
  cloud.stamp = stamp;
  // 9 x 11 = 99 points: fewer than icp_min_points, so ICP leaves these sweeps alone.
  for (int i = -4; i <= 4; ++i) {
    for (int j = -5; j <= 5; ++j) {
      const Eigen::Vector3f d =
          Eigen::Vector3f(1.0f, std::tan(step * (i + offset)), std::tan(step * (j + offset)))
              .normalized();
      cloud.points.push_back(range * d);
    }
  }
  cloud.width = static_cast<uint32_t>(cloud.points.size());
  return conversions::toMsg(cloud);
}

/// The markers with a vertex within the box [lo, hi].
std::vector<int> markersIn(const std::map<int, visualization_msgs::Marker>& markers,
                           const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::vector<int> ids;
  for (const auto& m : markers) {
    for (const geometry_msgs::Point& p : m.second.points) {
      const Eigen::Vector3d v(p.x, p.y, p.z);
      if ((v.array() >= lo.array()).all() && (v.array() <= hi.array()).all()) {
        ids.push_back(m.first);
        break;
      }
    }
  }
  return ids;
}

}  // namespace

// A surface seen again 0.45 m farther away moves there: the block it leaves
// (voxels_per_side 16 x 0.15 m: x blocks end at 52.8 m) keeps observed voxels
// but no zero crossing, and its marker is deleted by a DELETE for its id.
TEST_F(TsdfMapperNode, ABlockWhoseSurfaceLeftItGetsADeleteMarker) {
  // A sensor of its own, far from the tank and above everything mapped,
  // looking along x of `hull`.
  geometry_msgs::TransformStamped t;
  t.header.frame_id = "hull";
  t.child_frame_id = "test_target_sensor";
  t.transform.translation.x = 48.0;
  t.transform.translation.y = 1.2;
  t.transform.translation.z = 30.0;
  t.transform.rotation.w = 1.0;
  static_tf_->sendTransform(t);
  const Eigen::Vector3d lo(52.3, 0.6, 29.3), hi(52.8, 1.8, 30.7);      // the first surface
  const Eigen::Vector3d lo_b(52.9, 0.6, 29.3), hi_b(53.3, 1.8, 30.7);  // the second one
  ASSERT_TRUE(markersIn(markers_->markers(), lo, hi_b).empty());

  // The surface at 4.65 m (x 52.6 to 52.65), two interleaved grids of rays.
  double stamp = replay_->sweeps.back().header.stamp.toSec() + 1.0;
  Counters before = status_->latest();
  for (const float offset : {0.0f, 0.5f}) {
    const Counters c = publish(capSweep(stamp += 0.1, 4.65f, offset));
    ASSERT_EQ(c.at("integrated"), before.at("integrated") + 1)
        << "dropped without tf: " << c.at("dropped_no_tf") - before.at("dropped_no_tf");
    before = c;
  }
  std::vector<int> first;
  ASSERT_TRUE(markers_->waitUntil([&](const std::map<int, visualization_msgs::Marker>& m) {
    first = markersIn(m, lo, hi);
    return !first.empty();
  })) << "no marker of the first surface";
  EXPECT_TRUE(markersIn(markers_->markers(), lo_b, hi_b).empty());
  const size_t delete_alls = markers_->deleteAlls();

  // The same rays end 0.45 m farther (x 53.05 to 53.1), five times as often.
  for (int k = 0; k < 10; ++k) {
    const Counters c = publish(capSweep(stamp += 0.1, 5.1f, 0.5f * (k % 2)));
    ASSERT_EQ(c.at("integrated"), before.at("integrated") + 1) << "sweep " << k;
    before = c;
  }
  EXPECT_TRUE(markers_->waitUntil([&](const std::map<int, visualization_msgs::Marker>& m) {
    return markersIn(m, lo, hi).empty() && !markersIn(m, lo_b, hi_b).empty();
  })) << "the first surface's markers stay or the second's do not come";
  const std::vector<int> deleted = markers_->deleted();
  for (const int id : first) {
    EXPECT_GE(std::count(deleted.begin(), deleted.end(), id), 1) << "no DELETE for marker " << id;
    EXPECT_EQ(markers_->markers().count(id), 0u) << id;
  }
  EXPECT_EQ(markers_->deleteAlls(), delete_alls);  // removed one by one, not all at once
  EXPECT_EQ(markers_->foreign(), 0u);
  std::printf("surface moved: %zu marker(s) deleted, %zu marker(s) of the new surface\n",
              first.size(), markersIn(markers_->markers(), lo_b, hi_b).size());
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_tsdf_mapper_node");
  return RUN_ALL_TESTS();
}
