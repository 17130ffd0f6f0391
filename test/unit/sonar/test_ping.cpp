// Sonar pings: every dtype and byte order of SonarImageData, and the checks
// that turn a malformed ping into a clear error.

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/sonar/ping.h"

using namespace hull_modelling;
using sonar::Dtype;
using sonar::Ping;

namespace {

// 3 ranges x 2 beams.
Ping smallPing(uint32_t dtype, const std::vector<uint8_t>& data) {
  Ping p;
  p.beam_count = 2;
  p.beam_directions = {Eigen::Vector3f(0, 0.1f, 1), Eigen::Vector3f(0, -0.1f, 1)};
  p.ranges = {0.5f, 0.6f, 0.7f};
  p.dtype = dtype;
  p.data = data;
  return p;
}

std::string errorOf(const Ping& p) {
  try {
    sonar::validatePing(p);
  } catch (const common::FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SonarPing, DtypeSizesAndNames) {
  const size_t sizes[] = {1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
  for (uint32_t d = 0; d < 10; ++d) EXPECT_EQ(sonar::dtypeSize(d), sizes[d]) << d;
  EXPECT_EQ(sonar::dtypeSize(10), 0u);
  EXPECT_STREQ(sonar::dtypeName(8), "float32");
  EXPECT_STREQ(sonar::dtypeName(42), "unknown");
}

TEST(SonarPing, HandDecodedSamples) {
  // uint16 big endian 0x0100 = 256: 256 * 255 / 65535.
  Ping p = smallPing(2, std::vector<uint8_t>(12, 0));
  p.is_bigendian = true;
  p.data[0] = 0x01;
  p.data[2] = 0xff;
  p.data[3] = 0xff;
  std::vector<float> v = sonar::decodeIntensities(p);
  EXPECT_NEAR(v[0], 256.0 * 255.0 / 65535.0, 1e-3);  // on the 1/1024 grid
  EXPECT_NEAR(v[1], 255.0f, 1e-4);
  EXPECT_EQ(v[2], 0.0f);
  // int8: -5 is 0, 127 full scale.
  p = smallPing(1, {static_cast<uint8_t>(-5), 127, 0, 0, 0, 0});
  v = sonar::decodeIntensities(p);
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_NEAR(v[1], 255.0f, 1e-4);
  // float32 little endian: 0.5 is 127.5; NaN and infinity are 0.
  std::vector<uint8_t> bytes(24, 0);
  const float f[3] = {0.5f, std::numeric_limits<float>::quiet_NaN(),
                      std::numeric_limits<float>::infinity()};
  std::memcpy(bytes.data(), f, sizeof f);
  v = sonar::decodeIntensities(smallPing(8, bytes));
  EXPECT_NEAR(v[0], 127.5f, 1e-4);
  EXPECT_EQ(v[1], 0.0f);
  EXPECT_EQ(v[2], 0.0f);
}

TEST(SonarPing, EveryDtypeAndByteOrderRoundTrips) {
  std::vector<float> image;
  for (int i = 0; i < 6; ++i) image.push_back(17.0f + 40.0f * i);  // 17 ... 217
  for (uint32_t d = 0; d < 10; ++d) {
    for (bool big : {false, true}) {
      Ping p = smallPing(d, sonar::encodeIntensities(image, d, big));
      p.is_bigendian = big;
      const std::vector<float> back = sonar::decodeIntensities(p);
      // Within half a step of the type (its largest value is 255).
      const double largest[] = {255.0,
                                127.0,
                                65535.0,
                                32767.0,
                                4294967295.0,
                                2147483647.0,
                                1.8446744073709552e19,
                                9.223372036854776e18,
                                0.0,
                                0.0};
      const double step = largest[d] > 0.0 ? 255.0 / largest[d] : 0.0;
      for (size_t i = 0; i < image.size(); ++i) {
        EXPECT_NEAR(back[i], image[i], 0.5 * step + 1e-3) << sonar::dtypeName(d) << " " << big;
      }
    }
  }
  EXPECT_THROW(sonar::encodeIntensities(image, 12, false), std::invalid_argument);
}

TEST(SonarPing, MalformedPingsSayWhatIsWrong) {
  const Ping good = smallPing(0, std::vector<uint8_t>(6, 10));
  EXPECT_EQ(errorOf(good), "");
  Ping p = good;
  p.data.pop_back();
  EXPECT_NE(errorOf(p).find("5 bytes of data for 3 ranges x 2 beams"), std::string::npos);
  p = good;
  p.dtype = 11;
  EXPECT_NE(errorOf(p).find("unknown dtype 11"), std::string::npos);
  p = good;
  p.beam_count = 3;
  EXPECT_NE(errorOf(p).find("2 beam directions for 3 beams"), std::string::npos);
  p = good;
  p.beam_directions[1] = Eigen::Vector3f(0, std::nanf(""), 1);
  EXPECT_NE(errorOf(p).find("beam 1 has a zero or non-finite direction"), std::string::npos);
  p = good;
  p.beam_directions[0] = Eigen::Vector3f::Zero();
  EXPECT_NE(errorOf(p).find("beam 0"), std::string::npos);
  p = good;
  p.ranges[2] = 0.55f;
  EXPECT_NE(errorOf(p).find("range bin 2"), std::string::npos);
  p = good;
  p.beam_count = 0;
  p.beam_directions.clear();
  EXPECT_NE(errorOf(p).find("no beams"), std::string::npos);
  EXPECT_THROW(sonar::decodeIntensities(p), common::FormatError);
}
