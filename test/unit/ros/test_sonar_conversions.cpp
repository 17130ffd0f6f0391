// ProjectedSonarImage to a sonar ping: every field carried over, and a
// malformed message caught by the ping's checks; the inspection map's voxels as
// a marker.

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/ros/sonar_conversions.h"

using namespace hull_modelling;

TEST(SonarConversions, EveryFieldOfAProjectedSonarImage) {
  hull_modelling::ProjectedSonarImage msg;
  msg.header.stamp = ros::Time(12, 500000000);
  msg.header.frame_id = "auv/sonar";
  geometry_msgs::Vector3 a, b;
  a.z = 1.0;
  b.y = -0.5;
  b.z = 0.8660254;
  msg.beam_directions = {a, b};
  msg.ranges = {0.5f, 1.0f, 1.5f};
  msg.image.beam_count = 2;
  msg.image.dtype = hull_modelling::SonarImageData::DTYPE_UINT16;
  msg.image.is_bigendian = true;
  msg.image.data.assign(12, 0);
  msg.image.data[10] = 0xff;  // bin 2, beam 1: 0xff00 big endian
  const sonar::Ping p = conversions::pingFromMsg(msg);
  EXPECT_DOUBLE_EQ(p.stamp, 12.5);
  EXPECT_EQ(p.frame_id, "auv/sonar");
  ASSERT_EQ(p.beam_directions.size(), 2u);
  EXPECT_FLOAT_EQ(p.beam_directions[1].y(), -0.5f);
  EXPECT_EQ(p.ranges, msg.ranges);
  EXPECT_EQ(p.beam_count, 2u);
  EXPECT_EQ(p.dtype, 2u);
  EXPECT_TRUE(p.is_bigendian);
  const std::vector<float> v = sonar::decodeIntensities(p);
  EXPECT_NEAR(v[5], 0xff00 * 255.0 / 65535.0, 1e-3);
  msg.image.data.pop_back();
  EXPECT_THROW(sonar::validatePing(conversions::pingFromMsg(msg)), common::FormatError);
}

TEST(SonarConversions, TheMirrorHasMarineAcousticMsgsChecksum) {
  // marine_acoustic_msgs/ProjectedSonarImage's md5sum, as its generated code
  // publishes it: rosbag and topics match types by it, so a driver's bags read
  // as hull_modelling/ProjectedSonarImage.
  EXPECT_STREQ(ros::message_traits::MD5Sum<hull_modelling::ProjectedSonarImage>::value(),
               "c72fc8e29ab227a547720a36666022fd");
}

TEST(SonarConversions, OccupiedVoxelsAsOneCubeListColouredByDepthOrHits) {
  std::vector<sonar::OccupiedVoxel> voxels(3);
  voxels[0].centre = Eigen::Vector3f(1.0f, 2.0f, -1.5f);
  voxels[0].hits = 5;
  voxels[1].centre = Eigen::Vector3f(1.1f, 2.0f, -1.5f);
  voxels[1].hits = 40;
  voxels[2].centre = Eigen::Vector3f(1.0f, 2.0f, -0.5f);
  voxels[2].hits = 5;
  const auto same = [](const std_msgs::ColorRGBA& a, const std_msgs::ColorRGBA& b) {
    return a.r == b.r && a.g == b.g && a.b == b.b;
  };
  const visualization_msgs::Marker depth =
      conversions::toMarker(voxels, 0.1, conversions::VoxelColour::kDepth);
  EXPECT_EQ(depth.type, visualization_msgs::Marker::CUBE_LIST);
  EXPECT_EQ(depth.action, visualization_msgs::Marker::ADD);
  EXPECT_DOUBLE_EQ(depth.scale.x, 0.1);
  EXPECT_DOUBLE_EQ(depth.scale.z, 0.1);
  ASSERT_EQ(depth.points.size(), 3u);
  ASSERT_EQ(depth.colors.size(), 3u);
  EXPECT_NEAR(depth.points[1].x, 1.1, 1e-6);
  EXPECT_NEAR(depth.points[2].z, -0.5, 1e-6);
  EXPECT_TRUE(same(depth.colors[0], depth.colors[1]));  // one depth, one colour
  EXPECT_FALSE(same(depth.colors[0], depth.colors[2]));
  EXPECT_EQ(depth.colors[0].a, 1.0f);

  const visualization_msgs::Marker hits =
      conversions::toMarker(voxels, 0.1, conversions::VoxelColour::kHits);
  EXPECT_TRUE(same(hits.colors[0], hits.colors[2]));  // as many hits, one colour
  EXPECT_FALSE(same(hits.colors[0], hits.colors[1]));
  EXPECT_TRUE(same(hits.colors[0], depth.colors[0]));  // both ends of one colour map
  EXPECT_TRUE(same(hits.colors[1], depth.colors[2]));

  const visualization_msgs::Marker none =
      conversions::toMarker({}, 0.1, conversions::VoxelColour::kDepth);
  EXPECT_EQ(none.action, visualization_msgs::Marker::DELETE);
  EXPECT_EQ(none.ns, depth.ns);
  EXPECT_EQ(none.id, depth.id);

  EXPECT_EQ(conversions::parseVoxelColour("hits"), conversions::VoxelColour::kHits);
  EXPECT_THROW(conversions::parseVoxelColour("height"), std::invalid_argument);
}
