// rostest for leica_publisher on data/export.xml (see leica_publisher.test).

#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/Marker.h>

#include "hull_modelling/ros/point_cloud_conversions.h"

using namespace hull_modelling;

namespace {

template <typename M>
boost::shared_ptr<const M> waitFor(const std::string& topic) {
  return ros::topic::waitForMessage<M>(topic, ros::Duration(20.0));
}

std::vector<std::string> fieldNames(const sensor_msgs::PointCloud2& msg) {
  std::vector<std::string> names;
  for (const sensor_msgs::PointField& f : msg.fields) names.push_back(f.name);
  return names;
}

}  // namespace

TEST(LeicaPublisher, PublishesEachScanInTheFrameOfTheFirstSetup) {
  const auto wall = waitFor<sensor_msgs::PointCloud2>("scans/wall");
  ASSERT_TRUE(wall);
  EXPECT_EQ(wall->header.frame_id, "leica");
  EXPECT_EQ(fieldNames(*wall), (std::vector<std::string>{"x", "y", "z", "intensity", "rgb", "snr",
                                                         "h_index", "v_index"}));
  const common::PointCloud w = conversions::fromMsg(*wall);
  ASSERT_EQ(w.size(), 9u);
  EXPECT_EQ(w.points[5], Eigen::Vector3f(5.f, 0.5f, 0.25f));  // h 2, v 1
  EXPECT_EQ(w.colors[5], (common::Rgb{200, 20, 10}));
  EXPECT_EQ(w.intensity[5], 1002.f);
  EXPECT_EQ(w.scalar("snr")->values[5], 41.f);

  const auto floor = waitFor<sensor_msgs::PointCloud2>("scans/floor");
  ASSERT_TRUE(floor);
  const common::PointCloud f = conversions::fromMsg(*floor);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f.points[3], Eigen::Vector3f(10.5f, 0.5f, -1.5f));  // setup 2 is 10 m east
  EXPECT_TRUE(f.colors.empty());
}

TEST(LeicaPublisher, PublishesTheMergedCloud) {
  const auto cloud = waitFor<sensor_msgs::PointCloud2>("cloud");
  ASSERT_TRUE(cloud);
  EXPECT_EQ(cloud->width * cloud->height, 13u);
  // The floor has no colour, so neither has the merged cloud.
  EXPECT_EQ(fieldNames(*cloud),
            (std::vector<std::string>{"x", "y", "z", "intensity", "snr", "h_index", "v_index"}));
}

TEST(LeicaPublisher, PublishesTheGridMesh) {
  const auto mesh = waitFor<visualization_msgs::Marker>("mesh");
  ASSERT_TRUE(mesh);
  EXPECT_EQ(mesh->type, visualization_msgs::Marker::TRIANGLE_LIST);
  EXPECT_EQ(mesh->header.frame_id, "leica");
  EXPECT_EQ(mesh->points.size(), 3u * (8 + 2));  // 2 x 2 and 1 x 1 cells, two triangles each
}

TEST(LeicaPublisher, SurveyedPointsAreFrames) {
  tf2_ros::Buffer buffer;
  tf2_ros::TransformListener listener(buffer);
  const geometry_msgs::TransformStamped cp =
      buffer.lookupTransform("leica", "leica/CP_1", ros::Time(0), ros::Duration(20.0));
  EXPECT_DOUBLE_EQ(cp.transform.translation.x, 3.25);
  EXPECT_DOUBLE_EQ(cp.transform.translation.y, 4.5);
  EXPECT_DOUBLE_EQ(cp.transform.translation.z, 0.5);
  const geometry_msgs::TransformStamped s1 =
      buffer.lookupTransform("leica", "leica/S1", ros::Time(0), ros::Duration(5.0));
  EXPECT_DOUBLE_EQ(s1.transform.translation.z, -1.5);  // the station is below the instrument
  std::vector<double> origin;
  ASSERT_TRUE(ros::param::get("/leica_publisher/frame_origin", origin));
  EXPECT_EQ(origin, (std::vector<double>{2600000.0, 1200000.0, 401.5}));
}

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  ros::init(argc, argv, "test_leica_publisher");
  ros::NodeHandle nh;
  return RUN_ALL_TESTS();
}
