// Drives the lidar_odometry node (started by lidar_odometry.test) with simulated
// sweeps of the tank, published one at a time, and checks its outputs.

#include <algorithm>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>

#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "hull_modelling/sim/survey.h"
#include "ros_test_support.h"
#include "test_support.h"

using namespace hull_modelling;
using hull_modelling::test::TempDir;

namespace {

const std::string kNode = "/lidar_odometry";

/// Keeps the sweeps of a simulated survey.
class SweepSink : public sim::SurveySink {
 public:
  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    sweeps.push_back(conversions::toMsg(sweep));
  }
  void odometry(const std::string&, double, const Eigen::Isometry3d&) override {}
  void groundTruth(const std::string&, double, const Eigen::Isometry3d&) override {}
  std::vector<sensor_msgs::PointCloud2> sweeps;
};

/// Collects the latest messages of a topic.
template <typename Msg>
class Collector {
 public:
  Collector(ros::NodeHandle& nh, const std::string& topic) {
    sub_ = nh.subscribe<Msg>(topic, 100, [this](const typename Msg::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      messages_.push_back(*m);
      cv_.notify_all();
    });
  }
  bool connected() const { return sub_.getNumPublishers() > 0; }
  size_t size() {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_.size();
  }
  std::vector<Msg> messages() {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
  }
  /// Waits up to `seconds` for a message that satisfies `pred`, and returns it.
  template <typename Pred>
  std::optional<Msg> waitFor(Pred pred, double seconds) {
    std::unique_lock<std::mutex> lock(mutex_);
    std::optional<Msg> found;
    cv_.wait_for(lock, std::chrono::duration<double>(seconds), [&] {
      for (const Msg& m : messages_) {
        if (pred(m)) found = m;
      }
      return found.has_value();
    });
    return found;
  }
  /// Waits up to `seconds` for more than `count` messages.
  bool waitForMoreThan(size_t count, double seconds) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                        [&] { return messages_.size() > count; });
  }

 private:
  ros::Subscriber sub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Msg> messages_;
};

class LidarOdometryNode : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { setup_.run(setUpSuite); }
  void SetUp() override { ASSERT_FALSE(setup_.failed()) << setup_.error(); }
  static void setUpSuite() {
    nh_ = new ros::NodeHandle;
    spinner_ = new ros::AsyncSpinner(2);
    spinner_->start();
    tf_buffer_ = new tf2_ros::Buffer;
    tf_listener_ = new tf2_ros::TransformListener(*tf_buffer_);
    odom_ = new Collector<nav_msgs::Odometry>(*nh_, kNode + "/odom");
    edges_ = new Collector<sensor_msgs::PointCloud2>(*nh_, kNode + "/edges");
    path_ = new Collector<nav_msgs::Path>(*nh_, kNode + "/path");
    local_map_ = new Collector<sensor_msgs::PointCloud2>(*nh_, kNode + "/local_map");
    points_ = new ros::Publisher(nh_->advertise<sensor_msgs::PointCloud2>("/ouster/points", 1));

    sim::SurveyConfig c;
    c.world = "tank";
    c.scenario = "mav";
    c.duration = 2.0;
    c.lidar.rows = 32;
    c.lidar.columns = 512;
    sim::SurveySimulator simulator(c);
    simulator.run(sink_);

    static_tf_ = new tf2_ros::StaticTransformBroadcaster;
    geometry_msgs::TransformStamped t = tf2::eigenToTransform(c.mav_T_lidar);
    t.header.stamp.fromSec(c.start_time);
    t.header.frame_id = "mav/base_link";
    t.child_frame_id = "mav/os_sensor";
    static_tf_->sendTransform(t);

    ros::service::waitForService(kNode + "/save_trajectory", ros::Duration(30.0));
    test::waitFor(
        [] {
          return points_->getNumSubscribers() > 0 && odom_->connected() && path_->connected() &&
                 edges_->connected() && local_map_->connected();
        },
        30.0);
  }
  static void TearDownTestSuite() {
    spinner_->stop();
    delete points_;
    delete local_map_;
    delete path_;
    delete edges_;
    delete odom_;
    delete static_tf_;
    delete tf_listener_;
    delete tf_buffer_;
    delete spinner_;
    delete nh_;
  }

  /// Publishes a cloud and returns the odometry it gives within `seconds`.
  static std::optional<nav_msgs::Odometry> publish(const sensor_msgs::PointCloud2& cloud,
                                                   double seconds = 10.0) {
    const size_t before = odom_->size();
    points_->publish(cloud);
    if (!odom_->waitForMoreThan(before, seconds)) return std::nullopt;
    return odom_->messages()[before];
  }

  static SaveFile::Response save(const std::string& service, const std::string& path) {
    SaveFile srv;
    srv.request.path = path;
    EXPECT_TRUE(ros::service::call(kNode + "/" + service, srv)) << service;
    return srv.response;
  }

  static hull_modelling::test::SuiteSetup setup_;
  static ros::NodeHandle* nh_;
  static ros::AsyncSpinner* spinner_;
  static tf2_ros::Buffer* tf_buffer_;
  static tf2_ros::TransformListener* tf_listener_;
  static tf2_ros::StaticTransformBroadcaster* static_tf_;
  static Collector<nav_msgs::Odometry>* odom_;
  static Collector<sensor_msgs::PointCloud2>* edges_;
  static Collector<nav_msgs::Path>* path_;
  static Collector<sensor_msgs::PointCloud2>* local_map_;
  static ros::Publisher* points_;
  static SweepSink sink_;
};

hull_modelling::test::SuiteSetup LidarOdometryNode::setup_;
ros::NodeHandle* LidarOdometryNode::nh_ = nullptr;
ros::AsyncSpinner* LidarOdometryNode::spinner_ = nullptr;
tf2_ros::Buffer* LidarOdometryNode::tf_buffer_ = nullptr;
tf2_ros::TransformListener* LidarOdometryNode::tf_listener_ = nullptr;
tf2_ros::StaticTransformBroadcaster* LidarOdometryNode::static_tf_ = nullptr;
Collector<nav_msgs::Odometry>* LidarOdometryNode::odom_ = nullptr;
Collector<sensor_msgs::PointCloud2>* LidarOdometryNode::edges_ = nullptr;
Collector<nav_msgs::Path>* LidarOdometryNode::path_ = nullptr;
Collector<sensor_msgs::PointCloud2>* LidarOdometryNode::local_map_ = nullptr;
ros::Publisher* LidarOdometryNode::points_ = nullptr;
SweepSink LidarOdometryNode::sink_;

constexpr size_t kSweeps = 12;  ///< sweeps sent by the first test

}  // namespace

// The tests run in this order and share the node's state.

TEST_F(LidarOdometryNode, PublishesOdometryTfPathEdgesAndLocalMapForEverySweep) {
  ASSERT_GE(sink_.sweeps.size(), kSweeps);
  ASSERT_GT(points_->getNumSubscribers(), 0u) << "the node does not subscribe to /ouster/points";
  for (size_t i = 0; i < kSweeps; ++i) {
    const sensor_msgs::PointCloud2& sweep = sink_.sweeps[i];
    const auto odom = publish(sweep);
    ASSERT_TRUE(odom) << "no odometry for sweep " << i;
    EXPECT_EQ(odom->header.frame_id, "mav/odom");
    EXPECT_EQ(odom->child_frame_id, "mav/base_link");
    EXPECT_EQ(odom->header.stamp, sweep.header.stamp) << i;
    const Eigen::Isometry3d pose = [&] {
      Eigen::Isometry3d p;
      tf2::fromMsg(odom->pose.pose, p);
      return p;
    }();
    EXPECT_TRUE(pose.matrix().allFinite()) << i;
    // The first sweep starts the odom frame at base_link.
    if (i == 0) {
      EXPECT_TRUE(pose.isApprox(Eigen::Isometry3d::Identity(), 1e-9));
    }
  }

  // tf odom -> base_link at the last sweep's stamp is the last odometry.
  const nav_msgs::Odometry last = odom_->messages().back();
  std::string error;
  ASSERT_TRUE(tf_buffer_->canTransform("mav/odom", "mav/base_link", last.header.stamp,
                                       ros::Duration(5.0), &error))
      << error;
  Eigen::Isometry3d from_odom;
  tf2::fromMsg(last.pose.pose, from_odom);
  const Eigen::Isometry3d from_tf = tf2::transformToEigen(
      tf_buffer_->lookupTransform("mav/odom", "mav/base_link", last.header.stamp));
  EXPECT_TRUE(from_tf.isApprox(from_odom, 1e-6));

  // The path holds every pose; the edges and the local map are in the odom frame.
  const auto path =
      path_->waitFor([](const nav_msgs::Path& p) { return p.poses.size() == kSweeps; }, 5.0);
  ASSERT_TRUE(path) << "no path with " << kSweeps << " poses";
  EXPECT_EQ(path->header.frame_id, "mav/odom");
  EXPECT_EQ(path->poses.back().header.stamp, last.header.stamp);
  ASSERT_TRUE(edges_->waitForMoreThan(0, 5.0));
  const sensor_msgs::PointCloud2 edges = edges_->messages().back();
  EXPECT_EQ(edges.header.frame_id, "mav/odom");
  EXPECT_GT(edges.width * edges.height, 0u);
  EXPECT_NO_THROW(conversions::fromMsg(edges));
  ASSERT_TRUE(local_map_->waitForMoreThan(0, 5.0));
  EXPECT_EQ(local_map_->messages().back().header.frame_id, "mav/odom");
  EXPECT_GT(local_map_->messages().back().width, 0u);
}

TEST_F(LidarOdometryNode, SkipsMalformedAndForeignSweepsAndKeepsRunning) {
  const size_t next = kSweeps;
  ASSERT_GT(sink_.sweeps.size(), next + 1);
  // No z field: fromMsg rejects it.
  sensor_msgs::PointCloud2 no_z = sink_.sweeps[next];
  no_z.fields.erase(std::remove_if(no_z.fields.begin(), no_z.fields.end(),
                                   [](const sensor_msgs::PointField& f) { return f.name == "z"; }),
                    no_z.fields.end());
  EXPECT_FALSE(publish(no_z, 1.5));
  // Truncated data.
  sensor_msgs::PointCloud2 truncated = sink_.sweeps[next];
  truncated.data.resize(truncated.data.size() / 3);
  EXPECT_FALSE(publish(truncated, 1.5));
  // A frame with no transform to base_link.
  sensor_msgs::PointCloud2 foreign = sink_.sweeps[next];
  foreign.header.frame_id = "elsewhere";
  EXPECT_FALSE(publish(foreign, 2.0));
  // The node is still there and tracks the next sweep.
  const auto odom = publish(sink_.sweeps[next]);
  ASSERT_TRUE(odom) << "the node stopped after bad sweeps";
  EXPECT_EQ(odom->header.stamp, sink_.sweeps[next].header.stamp);
}

TEST_F(LidarOdometryNode, SaveTrajectoryWritesOneTumPosePerProcessedSweep) {
  TempDir dir;
  const SaveFile::Response res = save("save_trajectory", dir.file("odom.tum"));
  ASSERT_TRUE(res.success) << res.message;
  const std::vector<nav_msgs::Odometry> odom = odom_->messages();
  const common::Trajectory tum = common::readTum(dir.file("odom.tum"));
  ASSERT_EQ(tum.size(), odom.size());
  for (size_t i = 0; i < odom.size(); ++i) {
    EXPECT_NEAR(tum.poses()[i].stamp, odom[i].header.stamp.toSec(), 1e-9) << i;
    EXPECT_NEAR(tum.poses()[i].translation.x(), odom[i].pose.pose.position.x, 1e-6) << i;
    EXPECT_NEAR(tum.poses()[i].translation.y(), odom[i].pose.pose.position.y, 1e-6) << i;
    EXPECT_NEAR(tum.poses()[i].translation.z(), odom[i].pose.pose.position.z, 1e-6) << i;
  }
  EXPECT_EQ(dir.list(), std::vector<std::string>{"odom.tum"});  // no temporary left

  const SaveFile::Response bad = save("save_trajectory", "/nonexistent_dir/odom.tum");
  EXPECT_FALSE(bad.success);
  EXPECT_FALSE(bad.message.empty());
  EXPECT_FALSE(save("save_trajectory", "").success);
}

TEST_F(LidarOdometryNode, SaveMapWritesTheEdgeMapAsPly) {
  TempDir dir;
  const SaveFile::Response res = save("save_map", dir.file("map.ply"));
  ASSERT_TRUE(res.success) << res.message;
  const common::PointCloud map = common::readPly(dir.file("map.ply")).vertices;
  EXPECT_GT(map.size(), 100u);
  EXPECT_FALSE(save("save_map", "/nonexistent_dir/map.ply").success);
}

TEST_F(LidarOdometryNode, ATimeJumpBackwardsRestartsTheOdometry) {
  const auto odom = publish(sink_.sweeps[0]);
  ASSERT_TRUE(odom);
  EXPECT_EQ(odom->header.stamp, sink_.sweeps[0].header.stamp);
  Eigen::Isometry3d pose;
  tf2::fromMsg(odom->pose.pose, pose);
  EXPECT_TRUE(pose.isApprox(Eigen::Isometry3d::Identity(), 1e-9));
  TempDir dir;
  ASSERT_TRUE(save("save_trajectory", dir.file("odom.tum")).success);
  EXPECT_EQ(common::readTum(dir.file("odom.tum")).size(), 1u);
  // The path starts again too.
  const size_t paths = path_->size();
  ASSERT_TRUE(publish(sink_.sweeps[1]));
  ASSERT_TRUE(path_->waitForMoreThan(paths, 5.0));
  EXPECT_EQ(path_->messages().back().poses.size(), 2u);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_lidar_odometry_node");
  return RUN_ALL_TESTS();
}
