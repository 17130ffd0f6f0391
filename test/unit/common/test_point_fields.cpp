#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/point_fields.h"

using namespace hull_modelling::common;

namespace {

PointCloud lidarCloud() {
  PointCloud c;
  c.width = 3;
  c.height = 2;
  c.points = {{1, 0, 0}, {NAN, NAN, NAN}, {0, 2, 0}, {0, 0, 3}, {1, 1, 1}, {-1, -2, -3}};
  c.intensity = {1, 0, 3, 4, 5, 6};
  c.time = {0.0, 0.001, 0.002, 0.05, 0.099, 0.099999999};
  c.reflectivity = {10, 0, 30, 40, 50, 60};
  c.ring = {0, 0, 0, 1, 1, 1};
  c.ambient = {100, 0, 300, 400, 500, 600};
  c.range_mm = {1000, 0, 2000, 3000, 1732, 3742};
  return c;
}

std::string errorOf(const PointLayout& layout, const std::vector<uint8_t>& data, uint32_t w,
                    uint32_t h, size_t row_step) {
  try {
    decodePoints(layout, data.data(), data.size(), w, h, row_step, "test cloud");
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(PointFields, OusterLayoutMatchesOusterRos) {
  const PointLayout l = ousterLayout();
  EXPECT_EQ(l.point_step, 48u);
  EXPECT_EQ(l.find("intensity")->offset, 16u);
  EXPECT_EQ(l.find("t")->offset, 20u);
  EXPECT_EQ(l.find("t")->type, FieldType::kUint32);
  EXPECT_EQ(l.find("ring")->offset, 26u);
  EXPECT_EQ(l.find("range")->offset, 32u);
  EXPECT_EQ(l.find("nope"), nullptr);
}

TEST(PointFields, EncodeDecodeRoundTripKeepsStructureAndFields) {
  const PointCloud c = lidarCloud();
  const PointLayout layout = layoutFor(c);
  ASSERT_EQ(layout.point_step, 48u);
  const std::vector<uint8_t> data = encodePoints(c, layout);
  ASSERT_EQ(data.size(), 6u * 48u);
  // Hand-check one record: point 5 has t = 99999999 ns at byte 20, range 3742 at 32.
  uint32_t t5, r5;
  std::memcpy(&t5, &data[5 * 48 + 20], 4);
  std::memcpy(&r5, &data[5 * 48 + 32], 4);
  EXPECT_EQ(t5, 99999999u);
  EXPECT_EQ(r5, 3742u);
  const PointCloud d = decodePoints(layout, data.data(), data.size(), 3, 2, 3 * 48);
  EXPECT_EQ(d.width, 3u);
  EXPECT_EQ(d.height, 2u);
  EXPECT_TRUE(d.isOrganized());
  EXPECT_FALSE(d.isValid(1));
  EXPECT_EQ(d.countValid(), 5u);
  for (size_t i : {0, 2, 3, 4, 5}) EXPECT_EQ(d.points[i], c.points[i]);
  EXPECT_EQ(d.intensity, c.intensity);
  EXPECT_EQ(d.reflectivity, c.reflectivity);
  EXPECT_EQ(d.ring, c.ring);
  EXPECT_EQ(d.ambient, c.ambient);
  EXPECT_EQ(d.range_mm, c.range_mm);
  for (size_t i = 0; i < 6; ++i) EXPECT_NEAR(d.time[i], c.time[i], 0.5e-9);
}

TEST(PointFields, RowPaddingBigEndianAndFloatTime) {
  // Two rows of one point each, 4 bytes of padding per row; big-endian float
  // x, y, z and a float "time" in seconds.
  PointLayout l;
  l.point_step = 16;
  l.big_endian = true;
  l.fields = {{"x", 0, FieldType::kFloat32, 1},
              {"y", 4, FieldType::kFloat32, 1},
              {"z", 8, FieldType::kFloat32, 1},
              {"time", 12, FieldType::kFloat32, 1}};
  std::vector<uint8_t> data(2 * 20, 0);
  const float values[2][4] = {{1.f, 2.f, 3.f, 0.05f}, {-1.f, 0.5f, 8.f, 0.075f}};
  for (int row = 0; row < 2; ++row) {
    for (int k = 0; k < 4; ++k) {
      uint8_t b[4];
      std::memcpy(b, &values[row][k], 4);
      for (int j = 0; j < 4; ++j) data[row * 20 + k * 4 + j] = b[3 - j];
    }
  }
  const PointCloud c = decodePoints(l, data.data(), data.size(), 1, 2, 20);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(-1.f, 0.5f, 8.f));
  EXPECT_NEAR(c.time[1], 0.075, 1e-7);
}

TEST(PointFields, CompactLayoutWithColourNormalsAndScalars) {
  PointCloud c;
  c.push_back({1, 2, 3});
  c.normals = {{0, 0, 1}};
  c.colors = {{200, 100, 50}};
  c.addScalar("snr").values = {42.f};
  const PointLayout l = layoutFor(c);
  EXPECT_EQ(l.point_step, 4u * 8u);  // x y z normal_x normal_y normal_z rgb snr
  const std::vector<uint8_t> data = encodePoints(c, l);
  const PointCloud d = decodePoints(l, data.data(), data.size(), 1, 1, l.point_step);
  EXPECT_EQ(d.colors[0], (Rgb{200, 100, 50}));
  EXPECT_EQ(d.normals[0], Eigen::Vector3f(0, 0, 1));
  ASSERT_NE(d.scalar("snr"), nullptr);
  EXPECT_EQ(d.scalar("snr")->values[0], 42.f);
}

TEST(PointFields, MalformedLayoutsAndBuffersAreRejected) {
  const PointLayout ouster = ousterLayout();
  std::vector<uint8_t> data(4 * 48, 0);
  EXPECT_EQ(errorOf(ouster, data, 2, 2, 96), "");
  EXPECT_NE(errorOf(ouster, data, 2, 3, 96).find("fewer than 2 x 3"), std::string::npos);
  EXPECT_NE(errorOf(ouster, data, 4, 1, 96).find("row step 96 is smaller"), std::string::npos);
  EXPECT_NE(errorOf(ouster, data, 1, 0xffffffffu, 1ull << 62).find("fewer than"),
            std::string::npos);
  PointLayout no_z = ouster;
  no_z.fields.erase(no_z.fields.begin() + 2);
  EXPECT_NE(errorOf(no_z, data, 2, 2, 96).find("no 'z' field"), std::string::npos);
  PointLayout outside = ouster;
  outside.point_step = 32;  // range at 32 no longer fits
  EXPECT_NE(errorOf(outside, data, 2, 2, 64).find("'range'"), std::string::npos);
  EXPECT_THROW(fieldTypeFromCode(9), FormatError);
  EXPECT_THROW(fieldTypeFromCode(0), FormatError);
  // Empty clouds decode to nothing, with no error.
  EXPECT_EQ(decodePoints(ouster, nullptr, 0, 0, 1, 0).size(), 0u);
}

TEST(PointCloud, ValidateAndSelect) {
  PointCloud c = lidarCloud();
  EXPECT_NO_THROW(c.validate());
  const PointCloud v = c.validOnly();
  EXPECT_EQ(v.size(), 5u);
  EXPECT_EQ(v.height, 1u);
  EXPECT_EQ(v.range_mm[1], 2000u);
  c.ring.pop_back();
  EXPECT_THROW(c.validate(), FormatError);
  c = lidarCloud();
  c.width = 4;
  EXPECT_THROW(c.validate(), FormatError);
}
