#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "hull_modelling/common/cloud_io.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/pcd_io.h"
#include "test_support.h"

using namespace hull_modelling::common;
using hull_modelling::test::TempDir;
using hull_modelling::test::writeText;

namespace {

const char* kHeader =
    "# .PCD v0.7 - Point Cloud Data file format\n"
    "VERSION 0.7\n"
    "FIELDS x y z intensity ring\n"
    "SIZE 4 4 4 4 2\n"
    "TYPE F F F F U\n"
    "COUNT 1 1 1 1 1\n"
    "WIDTH 2\n"
    "HEIGHT 2\n"
    "VIEWPOINT 0 0 0 1 0 0 0\n"
    "POINTS 4\n";

struct Rec {
  float x, y, z, intensity;
  uint16_t ring;
} __attribute__((packed));

std::string records() {
  const Rec r[4] = {{1, 2, 3, 10, 0}, {NAN, NAN, NAN, 0, 0}, {4, 5, 6, 20, 1}, {0, 0, 0, 0, 1}};
  return std::string(reinterpret_cast<const char*>(r), sizeof(r));
}

void expectCloud(const PointCloud& c) {
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.width, 2u);
  EXPECT_EQ(c.height, 2u);
  EXPECT_EQ(c.points[0], Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(c.points[2], Eigen::Vector3f(4, 5, 6));
  EXPECT_FALSE(c.isValid(1));  // NaN
  EXPECT_FALSE(c.isValid(3));  // all zero
  EXPECT_TRUE(std::isnan(c.points[3].x()));
  EXPECT_EQ(c.countValid(), 2u);
  EXPECT_EQ(c.intensity[2], 20.f);
  EXPECT_EQ(c.ring[2], 1);
}

// LZF with literal runs only: control byte n-1, then n bytes (n <= 32).
std::string lzfLiterals(const std::string& data) {
  std::string out;
  for (size_t i = 0; i < data.size(); i += 32) {
    const size_t n = std::min<size_t>(32, data.size() - i);
    out.push_back(static_cast<char>(n - 1));
    out += data.substr(i, n);
  }
  return out;
}

}  // namespace

TEST(PcdIo, ReadsAscii) {
  TempDir dir;
  writeText(
      dir.file("a.pcd"),
      std::string(kHeader) + "DATA ascii\n1 2 3 10 0\nnan nan nan 0 0\n4 5 6 20 1\n0 0 0 0 1\n");
  expectCloud(readPcd(dir.file("a.pcd")));
}

TEST(PcdIo, ReadsBinary) {
  TempDir dir;
  writeText(dir.file("b.pcd"), std::string(kHeader) + "DATA binary\n" + records());
  expectCloud(readCloud(dir.file("b.pcd")));
}

TEST(PcdIo, ReadsBinaryCompressed) {
  // Field-major payload: all x, then all y, ...
  const std::string aos = records();
  std::string soa;
  const size_t sizes[5] = {4, 4, 4, 4, 2};
  size_t offset = 0;
  for (size_t f = 0; f < 5; ++f) {
    for (size_t i = 0; i < 4; ++i) soa += aos.substr(i * 18 + offset, sizes[f]);
    offset += sizes[f];
  }
  const std::string packed = lzfLiterals(soa);
  std::string body = std::string(kHeader) + "DATA binary_compressed\n";
  const uint32_t sz[2] = {static_cast<uint32_t>(packed.size()), static_cast<uint32_t>(soa.size())};
  body.append(reinterpret_cast<const char*>(sz), 8);
  body += packed;
  TempDir dir;
  writeText(dir.file("c.pcd"), body);
  expectCloud(readPcd(dir.file("c.pcd")));
}

TEST(PcdIo, LzfBackReferencesExpandAsHandComputed) {
  // "abc" literal, then a back reference of length 6 at distance 3: "abcabcabc".
  // ctrl = (len - 2) << 5 | (distance - 1) >> 8 = 4 << 5, then low byte 2.
  const uint8_t in[] = {2, 'a', 'b', 'c', 4 << 5, 2};
  const std::vector<uint8_t> out = lzfDecompress(in, sizeof(in), 9);
  EXPECT_EQ(std::string(out.begin(), out.end()), "abcabcabc");
  EXPECT_THROW(lzfDecompress(in, sizeof(in), 10), FormatError);  // size disagrees
  const uint8_t bad_ref[] = {0, 'a', 4 << 5, 9};                 // reaches before the start
  EXPECT_THROW(lzfDecompress(bad_ref, sizeof(bad_ref), 7), FormatError);
  const uint8_t cut[] = {5, 'a', 'b'};  // literal run past the input
  EXPECT_THROW(lzfDecompress(cut, sizeof(cut), 6), FormatError);
}

TEST(PcdIo, MalformedFilesGiveClearErrors) {
  TempDir dir;
  auto error = [&](const std::string& name, const std::string& text) -> std::string {
    writeText(dir.file(name), text);
    try {
      readPcd(dir.file(name));
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error("t.pcd", std::string(kHeader) + "DATA binary\n" + records().substr(0, 50))
                .find("truncated"),
            std::string::npos);
  EXPECT_NE(error("s.pcd", std::string(kHeader) + "DATA ascii\n1 2 3 10 0\n").find("too short"),
            std::string::npos);
  EXPECT_NE(error("n.pcd", std::string(kHeader) +
                               "DATA ascii\n1 2 3 10 0\nx y z 1 1\n4 5 6 20 1\n0 0 0 0 1\n")
                .find("'x' is not a number"),
            std::string::npos);
  EXPECT_NE(
      error(
          "f.pcd",
          "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n")
          .find("different lengths"),
      std::string::npos);
  EXPECT_NE(error("w.pcd",
                  "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA ascii\n")
                .find("does not equal POINTS"),
            std::string::npos);
  EXPECT_NE(error("x.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n")
                .find("no 'z' field"),
            std::string::npos);
  EXPECT_NE(
      error("d.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\n").find("no DATA"),
      std::string::npos);
  EXPECT_NE(error("k.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA zip\n")
                .find("unknown DATA kind 'zip'"),
            std::string::npos);
  EXPECT_THROW(readPcd(dir.file("none.pcd")), IoError);
}

TEST(PcdIo, BinaryWriterRoundTrips) {
  PointCloud cloud;
  cloud.width = 2;
  cloud.height = 2;
  cloud.points = {{1.5f, -2.f, 3.25f}, {NAN, NAN, NAN}, {4.f, 5.f, 6.f}, {-7.f, 8.f, 9.f}};
  cloud.intensity = {10.f, 0.f, 20.5f, 30.f};
  cloud.colors = {{1, 2, 3}, {0, 0, 0}, {255, 128, 0}, {7, 8, 9}};
  cloud.addScalar("snr").values = {100.f, 0.f, 200.f, 65535.f};
  TempDir dir;
  writePcd(dir.file("w.pcd"), cloud);
  const PointCloud back = readPcd(dir.file("w.pcd"));
  EXPECT_EQ(back.width, 2u);
  EXPECT_EQ(back.height, 2u);
  ASSERT_EQ(back.size(), 4u);
  EXPECT_EQ(back.points[0], cloud.points[0]);
  EXPECT_FALSE(back.isValid(1));
  EXPECT_EQ(back.points[3], cloud.points[3]);
  EXPECT_EQ(back.intensity, cloud.intensity);
  EXPECT_EQ(back.colors, cloud.colors);
  ASSERT_NE(back.scalar("snr"), nullptr);
  EXPECT_EQ(back.scalar("snr")->values, cloud.scalar("snr")->values);
  const std::string text = hull_modelling::test::readText(dir.file("w.pcd"));
  EXPECT_NE(text.find("FIELDS x y z intensity rgb snr\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\n"),
            std::string::npos);
}

TEST(PcdIo, BinaryWriterPadsGapsInTheLidarLayout) {
  PointCloud cloud;
  cloud.resize(2);
  cloud.points = {{1.f, 2.f, 3.f}, {4.f, 5.f, 6.f}};
  cloud.intensity = {1.f, 2.f};
  cloud.time = {0.001, 0.002};
  cloud.ring = {3, 4};
  cloud.reflectivity = {5, 6};
  cloud.ambient = {7, 8};
  cloud.range_mm = {9000, 10000};
  TempDir dir;
  writePcd(dir.file("o.pcd"), cloud);
  const PointCloud back = readPcd(dir.file("o.pcd"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back.points[1], cloud.points[1]);
  EXPECT_EQ(back.ring, cloud.ring);
  EXPECT_EQ(back.reflectivity, cloud.reflectivity);
  EXPECT_EQ(back.ambient, cloud.ambient);
  EXPECT_EQ(back.range_mm, cloud.range_mm);
  ASSERT_EQ(back.time.size(), 2u);
  EXPECT_NEAR(back.time[1], 0.002, 1e-9);
  EXPECT_TRUE(back.scalars.empty());  // padding is not a field
}
