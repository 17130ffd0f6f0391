#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/ros/footprint_conversions.h"

using namespace hull_modelling;

namespace {

frames::Footprint footprint() {
  frames::Footprint f;
  f.stamp = 12.5;
  f.sequence = 7;
  f.hit = Eigen::Vector3d(1, 2, 3);
  f.normal = Eigen::Vector3d::UnitX();
  f.outline = {Eigen::Vector3d(1, 1, 4), Eigen::Vector3d(1, 3, 4), Eigen::Vector3d(1, 3, 2),
               Eigen::Vector3d(1, 1, 2)};
  return f;
}

}  // namespace

TEST(FootprintConversions, AFootprintIsAYellowSphereAndItsOutline) {
  visualization_msgs::MarkerArray a;
  conversions::appendFootprintMarkers(footprint(), "hull", 0.4, &a);
  ASSERT_EQ(a.markers.size(), 3u);
  const visualization_msgs::Marker& hit = a.markers[0];
  EXPECT_EQ(hit.ns, "hits");
  EXPECT_EQ(hit.id, 7);
  EXPECT_EQ(hit.header.frame_id, "hull");
  EXPECT_EQ(hit.type, visualization_msgs::Marker::SPHERE);
  EXPECT_DOUBLE_EQ(hit.scale.x, 0.4);
  EXPECT_DOUBLE_EQ(hit.pose.position.z, 3.0);
  EXPECT_EQ(hit.color.r, 1.0f);
  EXPECT_EQ(hit.color.g, 1.0f);
  EXPECT_EQ(hit.color.b, 0.0f);
  const visualization_msgs::Marker& outline = a.markers[1];
  EXPECT_EQ(outline.type, visualization_msgs::Marker::LINE_STRIP);
  ASSERT_EQ(outline.points.size(), 5u);  // closed
  EXPECT_EQ(outline.points[4], outline.points[0]);
  EXPECT_EQ(a.markers[2].ns, "labels");
  EXPECT_EQ(a.markers[2].action, visualization_msgs::Marker::DELETE);
}

TEST(FootprintConversions, ADefectIsRedWithItsLabelAndScore) {
  frames::Footprint f = footprint();
  f.defect = true;
  f.score = 0.756f;
  f.label = "corrosion";
  f.outline[2] = Eigen::Vector3d::Constant(std::nan(""));  // met nothing
  visualization_msgs::MarkerArray a;
  conversions::appendFootprintMarkers(f, "hull", 0.4, &a);
  ASSERT_EQ(a.markers.size(), 3u);
  EXPECT_EQ(a.markers[0].color.g, 0.0f);
  EXPECT_EQ(a.markers[1].color.g, 0.0f);
  EXPECT_EQ(a.markers[1].points.size(), 4u);
  const visualization_msgs::Marker& label = a.markers[2];
  EXPECT_EQ(label.type, visualization_msgs::Marker::TEXT_VIEW_FACING);
  EXPECT_EQ(label.action, visualization_msgs::Marker::ADD);
  EXPECT_EQ(label.text, "corrosion 0.76");
  EXPECT_GT(label.pose.position.x, 1.0);  // beside the hull, on the camera's side
}
