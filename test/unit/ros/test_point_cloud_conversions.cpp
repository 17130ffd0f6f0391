#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/ros/point_cloud_conversions.h"
#include "test_support.h"

using hull_modelling::common::FormatError;
using hull_modelling::common::PointCloud;
using namespace hull_modelling::conversions;

namespace {

std::vector<sensor_msgs::PointCloud2> readBag(const std::string& path) {
  rosbag::Bag bag(path, rosbag::bagmode::Read);
  std::vector<sensor_msgs::PointCloud2> msgs;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/ouster/points"))) {
    const auto msg = m.instantiate<sensor_msgs::PointCloud2>();
    if (msg) msgs.push_back(*msg);
  }
  return msgs;
}

struct RangeStats {
  size_t valid = 0;
  double min = 0, median = 0, max = 0, worst_norm_error = 0;
};

RangeStats rangeStats(const PointCloud& c) {
  std::vector<double> ranges;
  RangeStats s;
  for (size_t i = 0; i < c.size(); ++i) {
    if (!c.isValid(i)) {
      EXPECT_EQ(c.range_mm[i], 0u) << "invalid point " << i << " has a range";
      continue;
    }
    const double r = c.range_mm[i] * 1e-3;
    ranges.push_back(r);
    s.worst_norm_error = std::max(s.worst_norm_error, std::abs(c.points[i].norm() - r));
  }
  s.valid = ranges.size();
  std::sort(ranges.begin(), ranges.end());
  s.min = ranges.front();
  s.max = ranges.back();
  s.median = ranges[ranges.size() / 2];
  return s;
}

}  // namespace

TEST(PointCloudConversions, RealOs1_64SweepKeepsItsStructure) {
  const std::string path = hull_modelling::test::dataPath("ouster/os1_64_single.bag");
  HULL_REQUIRE_DATA(path);
  const auto msgs = readBag(path);
  ASSERT_EQ(msgs.size(), 1u);
  const PointCloud c = fromMsg(msgs[0]);
  EXPECT_EQ(c.height, 64u);
  EXPECT_EQ(c.width, 1024u);
  EXPECT_EQ(c.size(), 65536u);
  EXPECT_EQ(c.frame_id, "os_sensor");
  EXPECT_NEAR(c.stamp, 278.211490950, 1e-6);
  const RangeStats s = rangeStats(c);
  EXPECT_EQ(s.valid, 16749u);
  EXPECT_NEAR(s.min, 0.484, 0.001);
  EXPECT_NEAR(s.median, 2.113, 0.001);
  EXPECT_NEAR(s.max, 78.859, 0.001);
  EXPECT_LE(s.worst_norm_error, 0.015);
  for (uint32_t row = 0; row < c.height; ++row) EXPECT_EQ(c.ring[row * c.width + 100], row);
  const double max_t = *std::max_element(c.time.begin(), c.time.end());
  EXPECT_GT(max_t, 0.09);
  EXPECT_LT(max_t, 0.1);
  const float max_intensity = *std::max_element(c.intensity.begin(), c.intensity.end());
  EXPECT_NEAR(max_intensity, 1241.f, 1.f);
}

TEST(PointCloudConversions, RealOs1_128SweepsKeepTheirStructure) {
  const std::string path = hull_modelling::test::dataPath("ouster/os1_128_three.bag");
  HULL_REQUIRE_DATA(path);
  const auto msgs = readBag(path);
  ASSERT_EQ(msgs.size(), 3u);
  const size_t expected_valid[3] = {107647, 107357, 107532};
  const double expected_max[3] = {216.752, 246.864, 245.192};
  const double expected_median[3] = {11.320, 11.328, 11.424};
  for (size_t k = 0; k < 3; ++k) {
    const PointCloud c = fromMsg(msgs[k]);
    EXPECT_EQ(c.height, 128u);
    EXPECT_EQ(c.width, 1024u);
    const RangeStats s = rangeStats(c);
    EXPECT_EQ(s.valid, expected_valid[k]);
    EXPECT_NEAR(s.max, expected_max[k], 0.001);
    EXPECT_NEAR(s.median, expected_median[k], 0.002);
    EXPECT_GT(s.min, 1.26);
    EXPECT_LE(s.worst_norm_error, 0.015);
  }
}

TEST(PointCloudConversions, RoundTripIsByteExactForOusterClouds) {
  const std::string path = hull_modelling::test::dataPath("ouster/os1_64_single.bag");
  HULL_REQUIRE_DATA(path);
  const sensor_msgs::PointCloud2 msg = readBag(path).at(0);
  const sensor_msgs::PointCloud2 back = toMsg(fromMsg(msg));
  EXPECT_EQ(back.point_step, 48u);
  EXPECT_EQ(back.height, msg.height);
  EXPECT_EQ(back.width, msg.width);
  EXPECT_EQ(back.row_step, msg.row_step);
  EXPECT_EQ(back.is_dense, msg.is_dense);
  ASSERT_EQ(back.fields.size(), msg.fields.size());
  for (size_t i = 0; i < msg.fields.size(); ++i) {
    EXPECT_EQ(back.fields[i].name, msg.fields[i].name);
    EXPECT_EQ(back.fields[i].offset, msg.fields[i].offset);
    EXPECT_EQ(back.fields[i].datatype, msg.fields[i].datatype);
  }
  ASSERT_EQ(back.data.size(), msg.data.size());
  size_t differing = 0;
  for (size_t i = 0; i < msg.data.size(); ++i) differing += back.data[i] != msg.data[i];
  EXPECT_EQ(differing, 0u);
}

TEST(PointCloudConversions, MalformedMessagesAreRejectedWithAReason) {
  PointCloud c;
  c.frame_id = "mav/os_sensor";
  c.push_back({1, 2, 3});
  c.push_back({4, 5, 6});
  const sensor_msgs::PointCloud2 good = toMsg(c);
  EXPECT_EQ(fromMsg(good).size(), 2u);
  auto reason = [](const sensor_msgs::PointCloud2& m) -> std::string {
    try {
      fromMsg(m);
    } catch (const FormatError& e) {
      return e.what();
    }
    return "";
  };
  sensor_msgs::PointCloud2 m = good;
  m.data.resize(13);
  EXPECT_NE(reason(m).find("fewer than"), std::string::npos);
  EXPECT_NE(reason(m).find("mav/os_sensor"), std::string::npos);
  m = good;
  m.fields.erase(m.fields.begin());
  EXPECT_NE(reason(m).find("no 'x' field"), std::string::npos);
  m = good;
  m.point_step = 8;
  m.row_step = 16;
  EXPECT_NE(reason(m).find("outside the point step"), std::string::npos);
  m = good;
  m.fields[1].datatype = 42;
  EXPECT_NE(reason(m).find("unknown point field datatype 42"), std::string::npos);
  m = good;
  m.width = 3;
  EXPECT_NE(reason(m).find("row step"), std::string::npos);
  // An empty cloud is not an error: it has no points.
  sensor_msgs::PointCloud2 empty = good;
  empty.width = 0;
  empty.data.clear();
  EXPECT_EQ(fromMsg(empty).size(), 0u);
}
