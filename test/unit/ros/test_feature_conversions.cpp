// The tracked features as PointCloud2 x y z u v: the layout, the scale, and
// clouds that lack a field or data refused.

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/ros/feature_conversions.h"

using namespace hull_modelling;

namespace {

std::vector<fusion::TrackedFeature> twoFeatures() {
  fusion::TrackedFeature a, b;
  a.point = {0.5, -0.25, 2.0};
  a.pixel = {320.5, 240.0};
  b.point = {-1.0, 0.75, 4.0};
  b.pixel = {12.0, 470.25};
  return {a, b};
}

}  // namespace

TEST(FeatureConversions, FiveFloatFieldsInOrderWithTheScaleOnThePoints) {
  std_msgs::Header h;
  h.frame_id = "auv/camera_optical";
  const sensor_msgs::PointCloud2 m = conversions::featuresToMsg(h, twoFeatures(), 2.0);
  EXPECT_EQ(m.header.frame_id, "auv/camera_optical");
  ASSERT_EQ(m.fields.size(), 5u);
  const char* names[] = {"x", "y", "z", "u", "v"};
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(m.fields[i].name, names[i]);
    EXPECT_EQ(m.fields[i].offset, 4 * i);
    EXPECT_EQ(m.fields[i].datatype, sensor_msgs::PointField::FLOAT32);
  }
  EXPECT_EQ(m.point_step, 20u);
  EXPECT_EQ(m.width * m.height, 2u);
  // The second point, read from the bytes: (-2, 1.5, 8) scaled, pixel (12, 470.25).
  float v[5];
  std::memcpy(v, &m.data[m.point_step], sizeof v);
  EXPECT_FLOAT_EQ(v[0], -2.0f);
  EXPECT_FLOAT_EQ(v[1], 1.5f);
  EXPECT_FLOAT_EQ(v[2], 8.0f);
  EXPECT_FLOAT_EQ(v[3], 12.0f);
  EXPECT_FLOAT_EQ(v[4], 470.25f);
  const std::vector<fusion::TrackedFeature> back = conversions::featuresFromMsg(m);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_DOUBLE_EQ(back[0].point.z(), 4.0);
  EXPECT_DOUBLE_EQ(back[0].pixel.x(), 320.5);
}

TEST(FeatureConversions, MissingFieldsShortDataAndNaNs) {
  std_msgs::Header h;
  sensor_msgs::PointCloud2 m = conversions::featuresToMsg(h, twoFeatures());
  sensor_msgs::PointCloud2 no_v = m;
  no_v.fields.pop_back();
  EXPECT_THROW(conversions::featuresFromMsg(no_v), common::FormatError);
  sensor_msgs::PointCloud2 short_data = m;
  short_data.data.resize(m.data.size() - 1);
  EXPECT_THROW(conversions::featuresFromMsg(short_data), common::FormatError);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&m.data[8], &nan, sizeof nan);  // the first point's z
  const std::vector<fusion::TrackedFeature> kept = conversions::featuresFromMsg(m);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_DOUBLE_EQ(kept[0].point.x(), -1.0);
}
