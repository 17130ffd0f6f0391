#pragma once

// One ping of a forward-looking imaging sonar, as ProjectedSonarImage carries it
// (marine_acoustic_msgs field for field), without ROS: the beam directions and
// range table as given, and the samples in any of the message's dtypes.
//
// Sonar frame: z forward, x up, y = z cross x. Samples are stored range-bin
// major: bin r of beam b is sample r * beam_count + b.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hull_modelling {
namespace sonar {

/// The SonarImageData DTYPE_* constants.
enum class Dtype : uint32_t {
  kUint8 = 0,
  kInt8 = 1,
  kUint16 = 2,
  kInt16 = 3,
  kUint32 = 4,
  kInt32 = 5,
  kUint64 = 6,
  kInt64 = 7,
  kFloat32 = 8,
  kFloat64 = 9,
};

/// Bytes per sample of a dtype value; 0 for a value no dtype has.
size_t dtypeSize(uint32_t dtype);
/// "uint8", ..., "float64"; "unknown" for other values.
const char* dtypeName(uint32_t dtype);

struct Ping {
  double stamp = 0.0;    ///< s, time of transmission
  std::string frame_id;  ///< the sonar frame
  /// Unit (or at least non-zero) direction of each beam in the sonar frame.
  std::vector<Eigen::Vector3f> beam_directions;
  std::vector<float> ranges;  ///< m, centre of each range bin, increasing
  uint32_t beam_count = 0;
  uint32_t dtype = 0;  ///< a Dtype value
  bool is_bigendian = false;
  std::vector<uint8_t> data;  ///< ranges.size() * beam_count samples

  size_t rangeCount() const { return ranges.size(); }
};

/// Throws common::FormatError saying what is wrong: no beams or ranges, a beam
/// count that disagrees with the directions, a data length that disagrees with
/// the sizes and dtype, an unknown dtype, a non-finite or zero beam direction, or
/// ranges that are not finite, non-negative and increasing.
void validatePing(const Ping& ping);

/// The samples as intensities on the 8-bit scale, range-bin major: integer
/// types map their largest value to 255 (negative values of signed types to 0),
/// floating-point samples are in full-scale units (1 is 255) and are not
/// clamped; NaN samples become 0. Values are rounded to 1/1024 of an 8-bit
/// step. Validates the ping first (validatePing).
std::vector<float> decodeIntensities(const Ping& ping);
/// The same into `out` (resized; its memory reused from ping to ping).
void decodeIntensities(const Ping& ping, std::vector<float>* out);

/// The samples of `intensities` (8-bit scale, range-bin major) written in `dtype`
/// and byte order: the inverse of decodeIntensities up to the type's resolution.
/// Throws std::invalid_argument for an unknown dtype.
std::vector<uint8_t> encodeIntensities(const std::vector<float>& intensities, uint32_t dtype,
                                       bool big_endian);

}  // namespace sonar
}  // namespace hull_modelling
