// ProjectedSonarImage to a sonar ping: every field carried over, and a
// malformed message caught by the ping's checks.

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
