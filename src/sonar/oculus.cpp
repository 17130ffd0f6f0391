#include "hull_modelling/sonar/oculus.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace sonar {

namespace {

template <typename T>
T readLe(const std::vector<uint8_t>& b, size_t offset) {
  T v;
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, b.data() + offset, sizeof(T));
  uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  if (first == 0) std::reverse(bytes, bytes + sizeof(T));  // big-endian host
  std::memcpy(&v, bytes, sizeof(T));
  return v;
}

// Offsets of the fixed part of a SimplePingResult (version 0/1 layout).
constexpr size_t kHeaderSize = 16;
constexpr size_t kFlags = 20, kRange = 21, kPingId = 53, kFrequency = 61, kSoundSpeed = 85;
constexpr size_t kDataSize = 97, kResolution = 98, kRanges = 106, kBeams = 108;
constexpr size_t kImageOffset = 110, kImageSize = 114, kMessageSize = 118, kBearings = 122;

}  // namespace

std::vector<OculusPing> readOculusPings(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw common::IoError("cannot read " + path);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  std::vector<OculusPing> out;
  size_t at = 0;
  while (at < bytes.size()) {
    const auto fail = [&](const std::string& why) {
      return common::FormatError(path + ": message at offset " + std::to_string(at) + ": " + why);
    };
    if (bytes.size() - at < kBearings) throw fail("truncated header");
    std::vector<uint8_t> m(bytes.begin() + at, bytes.begin() + at + kBearings);
    if (readLe<uint16_t>(m, 0) != 0x4f53) throw fail("not an Oculus message (bad magic)");
    if (readLe<uint16_t>(m, 6) != 35) throw fail("not a SimplePingResult (message id)");
    const uint16_t version = readLe<uint16_t>(m, 8);
    if (version > 1) throw fail("SimplePingResult version " + std::to_string(version));
    const uint32_t payload = readLe<uint32_t>(m, 10);
    const uint32_t size = readLe<uint32_t>(m, kMessageSize);
    if (payload + kHeaderSize != size) throw fail("payload size and message size disagree");
    if (bytes.size() - at < size) throw fail("truncated message");
    m.assign(bytes.begin() + at, bytes.begin() + at + size);
    const uint8_t flags = m[kFlags];
    const uint16_t nr = readLe<uint16_t>(m, kRanges), nb = readLe<uint16_t>(m, kBeams);
    const uint8_t data_size = m[kDataSize];  // 0: 8 bits, 1: 16 bits
    const size_t sample = data_size == 0 ? 1 : data_size == 1 ? 2 : 0;
    if (sample == 0) throw fail("data size " + std::to_string(data_size));
    const size_t gain_prefix = (flags & 0x04) ? 4 : 0;  // per-row gain
    const uint32_t image_offset = readLe<uint32_t>(m, kImageOffset);
    const uint32_t image_size = readLe<uint32_t>(m, kImageSize);
    const size_t row = gain_prefix + nb * sample;
    if (nr == 0 || nb == 0 || image_size != nr * row || kBearings + 2u * nb > image_offset ||
        image_offset + static_cast<size_t>(image_size) > size) {
      throw fail("sizes disagree (ranges, beams, image offset and size)");
    }
    OculusPing p;
    p.ping_id = readLe<uint32_t>(m, kPingId);
    p.range = readLe<double>(m, kRange);
    p.range_resolution = readLe<double>(m, kResolution);
    p.frequency = readLe<double>(m, kFrequency);
    p.sound_speed = readLe<double>(m, kSoundSpeed);
    if (!(p.range_resolution > 0.0) || !std::isfinite(p.range_resolution)) {
      throw fail("range resolution is not positive");
    }
    Ping& ping = p.ping;
    ping.beam_count = nb;
    ping.dtype = static_cast<uint32_t>(sample == 1 ? Dtype::kUint8 : Dtype::kUint16);
    ping.is_bigendian = false;
    for (uint16_t b = 0; b < nb; ++b) {
      const double bearing = readLe<int16_t>(m, kBearings + 2u * b) * 0.01 * M_PI / 180.0;
      ping.beam_directions.emplace_back(0.0f, static_cast<float>(-std::sin(bearing)),
                                        static_cast<float>(std::cos(bearing)));
    }
    for (uint16_t r = 0; r < nr; ++r) {
      ping.ranges.push_back(static_cast<float>(r * p.range_resolution));
    }
    ping.data.reserve(static_cast<size_t>(nr) * nb * sample);
    for (uint16_t r = 0; r < nr; ++r) {
      const uint8_t* src = m.data() + image_offset + r * row + gain_prefix;
      ping.data.insert(ping.data.end(), src, src + nb * sample);
    }
    out.push_back(std::move(p));
    at += size;
  }
  return out;
}

}  // namespace sonar
}  // namespace hull_modelling
