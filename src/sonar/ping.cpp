#include "hull_modelling/sonar/ping.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace sonar {

namespace {

constexpr double kGrid = 1024.0;

bool hostIsBigEndian() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

// Calls f(T{}) with the C++ type of a dtype; false for an unknown dtype.
template <typename F>
bool withType(uint32_t dtype, F&& f) {
  switch (static_cast<Dtype>(dtype)) {
    case Dtype::kUint8:
      f(uint8_t{});
      return true;
    case Dtype::kInt8:
      f(int8_t{});
      return true;
    case Dtype::kUint16:
      f(uint16_t{});
      return true;
    case Dtype::kInt16:
      f(int16_t{});
      return true;
    case Dtype::kUint32:
      f(uint32_t{});
      return true;
    case Dtype::kInt32:
      f(int32_t{});
      return true;
    case Dtype::kUint64:
      f(uint64_t{});
      return true;
    case Dtype::kInt64:
      f(int64_t{});
      return true;
    case Dtype::kFloat32:
      f(float{});
      return true;
    case Dtype::kFloat64:
      f(double{});
      return true;
  }
  return false;
}

// 255 over the full scale of T (1 for floating point).
template <typename T>
double toEightBit() {
  if constexpr (std::is_floating_point_v<T>) {
    return 255.0;
  } else {
    return 255.0 / static_cast<double>(std::numeric_limits<T>::max());
  }
}

}  // namespace

size_t dtypeSize(uint32_t dtype) {
  size_t size = 0;
  withType(dtype, [&](auto t) { size = sizeof(t); });
  return size;
}

const char* dtypeName(uint32_t dtype) {
  static const char* const names[] = {"uint8", "int8",   "uint16", "int16",   "uint32",
                                      "int32", "uint64", "int64",  "float32", "float64"};
  return dtype < 10 ? names[dtype] : "unknown";
}

void validatePing(const Ping& ping) {
  using common::FormatError;
  if (ping.beam_count == 0) throw FormatError("sonar ping: no beams");
  if (ping.ranges.empty()) throw FormatError("sonar ping: no range bins");
  if (ping.beam_directions.size() != ping.beam_count) {
    throw FormatError("sonar ping: " + std::to_string(ping.beam_directions.size()) +
                      " beam directions for " + std::to_string(ping.beam_count) + " beams");
  }
  const size_t size = dtypeSize(ping.dtype);
  if (size == 0) throw FormatError("sonar ping: unknown dtype " + std::to_string(ping.dtype));
  const size_t expected = ping.ranges.size() * ping.beam_count * size;
  if (ping.data.size() != expected) {
    throw FormatError("sonar ping: " + std::to_string(ping.data.size()) + " bytes of data for " +
                      std::to_string(ping.ranges.size()) + " ranges x " +
                      std::to_string(ping.beam_count) + " beams of " + dtypeName(ping.dtype) +
                      " (" + std::to_string(expected) + " expected)");
  }
  for (size_t b = 0; b < ping.beam_directions.size(); ++b) {
    const Eigen::Vector3f& d = ping.beam_directions[b];
    if (!d.allFinite() || !(d.squaredNorm() > 1e-12f)) {
      throw FormatError("sonar ping: beam " + std::to_string(b) +
                        " has a zero or non-finite direction");
    }
  }
  for (size_t r = 0; r < ping.ranges.size(); ++r) {
    if (!std::isfinite(ping.ranges[r]) || ping.ranges[r] < 0.0f ||
        (r > 0 && !(ping.ranges[r] > ping.ranges[r - 1]))) {
      throw FormatError("sonar ping: range bin " + std::to_string(r) +
                        " is not finite, non-negative and beyond the previous one");
    }
  }
}

// x on the grid of 1/kGrid, halves to even (0 when not finite or beyond 1e15).
// Rounded by adding and taking away 2^52 + 2^51, exact below 2^51 and
// branch-free, so that the decoding loops vectorise.
inline float onGrid(double x) {
  constexpr double kRound = 6755399441055744.0;
  const double y = std::abs(x * kGrid);
  const double r = std::copysign((y + kRound) - kRound, x) * (1.0 / kGrid);
  return std::abs(x) < 1e15 ? static_cast<float>(r) : 0.0f;
}

RowDecoder::RowDecoder(const Ping& ping)
    : ping_(ping), swap_(ping.is_bigendian != hostIsBigEndian()) {
  validatePing(ping);
  withType(ping.dtype, [&](auto t) {
    using T = decltype(t);
    if constexpr (sizeof(T) == 1) {
      // One byte: a table of the 256 values.
      for (int k = 0; k < 256; ++k) {
        const T v = static_cast<T>(static_cast<uint8_t>(k));
        table_[k] = onGrid(std::max(0.0, static_cast<double>(v) * toEightBit<T>()));
      }
    }
  });
}

template <typename T>
void RowDecoder::decodeRun(const uint8_t* src, size_t n, float* out) const {
  if constexpr (sizeof(T) == 1) {
    for (size_t i = 0; i < n; ++i) out[i] = table_[src[i]];
    return;
  }
  const double scale = toEightBit<T>();
  if constexpr (std::is_floating_point_v<T>) {
    if (!swap_) {
      // The host's own floats: no byte shuffling.
      for (size_t i = 0; i < n; ++i) {
        T v;
        std::memcpy(&v, src + i * sizeof(T), sizeof(T));
        out[i] = onGrid(static_cast<double>(v) * scale);
      }
      return;
    }
  }
  for (size_t i = 0; i < n; ++i, src += sizeof(T)) {
    uint8_t bytes[sizeof(T)];
    std::memcpy(bytes, src, sizeof(T));
    if (swap_) std::reverse(bytes, bytes + sizeof(T));
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    double x = static_cast<double>(v) * scale;
    if constexpr (std::is_signed_v<T> && !std::is_floating_point_v<T>) x = std::max(x, 0.0);
    // On a grid of 1/1024 of an 8-bit step, so that one image sent in any type
    // fine enough for it decodes to the same values (thresholds see no ties).
    out[i] = onGrid(x);
  }
}

void RowDecoder::decodeBeam(size_t b, size_t r0, size_t r1, float* out) const {
  const size_t nb = ping_.beam_count;
  r1 = std::min(r1, ping_.ranges.size());
  if (r0 >= r1 || b >= nb) return;
  withType(ping_.dtype, [&](auto t) {
    using T = decltype(t);
    const uint8_t* src = ping_.data.data() + (r0 * nb + b) * sizeof(T);
    for (size_t r = r0; r < r1; ++r, src += nb * sizeof(T)) decodeRun<T>(src, 1, out + (r - r0));
  });
}

void RowDecoder::decode(size_t r0, size_t r1, size_t b0, size_t b1, float* image) const {
  const size_t nb = ping_.beam_count;
  r1 = std::min(r1, ping_.ranges.size());
  b1 = std::min<size_t>(b1, nb);
  if (r0 >= r1 || b0 >= b1) return;
  withType(ping_.dtype, [&](auto t) {
    using T = decltype(t);
    const uint8_t* data = ping_.data.data();
    if (b0 == 0 && b1 == nb) {
      decodeRun<T>(data + r0 * nb * sizeof(T), (r1 - r0) * nb, image + r0 * nb);
      return;
    }
    for (size_t r = r0; r < r1; ++r) {
      const size_t i = r * nb + b0;
      decodeRun<T>(data + i * sizeof(T), b1 - b0, image + i);
    }
  });
}

std::vector<float> decodeIntensities(const Ping& ping) {
  std::vector<float> out;
  decodeIntensities(ping, &out);
  return out;
}

void decodeIntensities(const Ping& ping, std::vector<float>* out) {
  const RowDecoder decoder(ping);
  out->resize(ping.ranges.size() * ping.beam_count);
  decoder.decode(0, ping.ranges.size(), 0, ping.beam_count, out->data());
}

std::vector<uint8_t> encodeIntensities(const std::vector<float>& intensities, uint32_t dtype,
                                       bool big_endian) {
  std::vector<uint8_t> out;
  const bool swap = big_endian != hostIsBigEndian();
  const bool known = withType(dtype, [&](auto t) {
    using T = decltype(t);
    const double scale = 1.0 / toEightBit<T>();
    out.resize(intensities.size() * sizeof(T));
    uint8_t* dst = out.data();
    for (float x : intensities) {
      T v;
      if constexpr (std::is_floating_point_v<T>) {
        v = static_cast<T>(x * scale);
      } else {
        // Rounded, within the type's range.
        long double y = std::round(static_cast<long double>(x) * scale);
        if (!std::isfinite(y)) y = 0.0L;
        const long double lo = 0.0L;
        const long double hi = static_cast<long double>(std::numeric_limits<T>::max());
        v = static_cast<T>(std::clamp(y, lo, hi));
      }
      uint8_t bytes[sizeof(T)];
      std::memcpy(bytes, &v, sizeof(T));
      if (swap) std::reverse(bytes, bytes + sizeof(T));
      std::memcpy(dst, bytes, sizeof(T));
      dst += sizeof(T);
    }
  });
  if (!known) throw std::invalid_argument("sonar: unknown dtype " + std::to_string(dtype));
  return out;
}

}  // namespace sonar
}  // namespace hull_modelling
