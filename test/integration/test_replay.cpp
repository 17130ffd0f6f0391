// The README's replay of a simulated MAV bag: lidar_odometry, marker_frame and
// tsdf_mapper, started from their launch files with default parameters (see
// replay.test), get the bag from `rosbag play --clock` with the bag's own
// odometry on /tf moved aside. Nothing supplies hull -> mav/odom but the
// marker's sightings, and the mesh saved in `hull` lies on the true hull.

#include <map>
#include <mutex>
#include <string>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <gtest/gtest.h>
#include <ros/ros.h>

#include <hull_modelling/SaveFile.h>

#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/ros/survey_writer.h"
#include "hull_modelling/sim/survey.h"
#include "test_support.h"

using namespace hull_modelling;

namespace {

// The latest counters of each node's status on /diagnostics, by status name.
class Status {
 public:
  explicit Status(ros::NodeHandle& nh)
      : sub_(nh.subscribe<diagnostic_msgs::DiagnosticArray>(
            "/diagnostics", 100, [this](const diagnostic_msgs::DiagnosticArray::ConstPtr& a) {
              std::lock_guard<std::mutex> lock(mutex_);
              for (const diagnostic_msgs::DiagnosticStatus& s : a->status) {
                for (const diagnostic_msgs::KeyValue& kv : s.values) {
                  values_[s.name][kv.key] = kv.value;
                }
                messages_[s.name] = s.message;
              }
            })) {}
  double value(const std::string& name, const std::string& key) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = values_[name].find(key);
    return it == values_[name].end() ? -1.0 : std::stod(it->second);
  }
  std::string message(const std::string& name) {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_[name];
  }

 private:
  std::mutex mutex_;
  std::map<std::string, std::map<std::string, std::string>> values_;
  std::map<std::string, std::string> messages_;
  ros::Subscriber sub_;
};

}  // namespace

TEST(Replay, BuildsTheMeshInHullFromTheMarkerSightings) {
  ros::NodeHandle nh;
  ros::AsyncSpinner spinner(1);
  spinner.start();
  Status status(nh);

  // 18 s of the default hull survey from 30 s in, as the MAV comes round the bow
  // to the marker (first seen some 7 s into the bag; by then it is more than
  // takeoff_radius from where the bag began, so it is mapped from there), with
  // the default OS1-64.
  test::TempDir dir;
  sim::SurveyConfig c;
  c.world = "hull";
  c.scenario = "mav";
  c.skip = 30.0;
  c.duration = 18.0;
  conversions::SurveyWriteOptions o;
  o.quiet = true;
  o.cloud_spacing = 5.0;
  const conversions::SurveyWriteResult written = conversions::writeSurvey(c, dir.path(), o);

  for (const char* service :
       {"/lidar_odometry/save_trajectory", "/marker_frame/reset", "/tsdf_mapper/save_mesh"}) {
    ASSERT_TRUE(ros::service::waitForService(service, ros::Duration(60.0))) << service;
  }
  const test::CommandResult play =
      test::runCommand("rosbag play --clock -q -d 1 " + written.bag_path + " /tf:=/tf_bag");
  ASSERT_EQ(play.status, 0) << play.output;
  ros::WallDuration(3.0).sleep();  // the last sweeps through the nodes, a status from each

  hull_modelling::SaveFile save;
  save.request.path = dir.file("mesh.ply");
  ASSERT_TRUE(ros::service::call("/tsdf_mapper/save_mesh", save));
  ASSERT_TRUE(save.response.success) << save.response.message;
  ros::WallDuration(0.5).sleep();  // the status the save published

  const std::string aligner = "/marker_frame: alignment", mapper = "/tsdf_mapper: mapping";
  EXPECT_EQ(status.message(aligner), "aligned");
  EXPECT_GE(status.value(aligner, "sightings_accepted"), 2.0);
  EXPECT_EQ(status.value(aligner, "poses_without_tf"), 0.0);
  // Sweeps before the first sighting wait for `hull`; after it they are mapped.
  EXPECT_GT(status.value(mapper, "dropped_waiting_for_world_frame"), 0.0);
  EXPECT_GE(status.value(mapper, "integrated"), 50.0);
  const common::TriangleMesh mesh = common::readPly(save.request.path);
  const common::TriangleMesh truth = common::readPly(dir.file("ground_truth/mesh.ply"));

  // The vertices on the shell against the true hull: in the structure's box in
  // `hull` with 0.3 m around it (the quay lies 1.5 m off the port side), below
  // the deck (the railings on it, 6 cm thick, are thinner than a voxel).
  const sim::World world = sim::makeWorld(c);
  Eigen::AlignedBox3d box(world.structure_box.min() - Eigen::Vector3d::Constant(0.3),
                          world.structure_box.max() + Eigen::Vector3d::Constant(0.3));
  box.max().z() = c.hull.freeboard - c.hull.marker_height;
  std::vector<Eigen::Vector3f> on_structure;
  for (const Eigen::Vector3f& v : mesh.vertices.points) {
    if (box.contains(v.cast<double>())) on_structure.push_back(v);
  }
  ASSERT_GT(on_structure.size(), 1000u) << mesh.vertices.points.size() << " vertices in all";
  const mesh::ClosestPointQuery query(truth);
  const std::vector<double> d = query.distances(on_structure, 2.0);
  double sum = 0.0;
  size_t far = 0;
  for (double x : d) {
    if (!std::isfinite(x)) {
      ++far;
      x = 2.0;
    }
    sum += x;
  }
  const double mean = sum / d.size();
  std::printf(
      "%zu of %zu vertices on the shell: mean distance to the true hull %.3f m, "
      "%zu beyond 2 m; %.0f sightings, %.0f sweeps mapped, %.0f waited for hull\n",
      on_structure.size(), mesh.vertices.points.size(), mean, far,
      status.value(aligner, "sightings_accepted"), status.value(mapper, "integrated"),
      status.value(mapper, "dropped_waiting_for_world_frame"));
  EXPECT_LT(mean, 0.05);
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_replay");
  return RUN_ALL_TESTS();
}
