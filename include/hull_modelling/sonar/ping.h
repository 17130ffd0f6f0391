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
/// step (halves to even). Validates the ping first (validatePing).
std::vector<float> decodeIntensities(const Ping& ping);
/// The same into `out` (resized; its memory reused from ping to ping).
void decodeIntensities(const Ping& ping, std::vector<float>* out);

/// decodeIntensities range bin by range bin, for a detector that stops reading
/// a ping once every beam has its return.
class RowDecoder {
 public:
  /// Validates the ping (validatePing); the ping must outlive the decoder.
  explicit RowDecoder(const Ping& ping);
  /// Range bins [r0, r1) of beams [b0, b1) into image (all bins and beams,
  /// range-bin major); bins and beams past the last are ignored.
  void decode(size_t r0, size_t r1, size_t b0, size_t b1, float* image) const;
  /// Bins [r0, r1) of beam b into out[0, r1 - r0).
  void decodeBeam(size_t b, size_t r0, size_t r1, float* out) const;

 private:
  template <typename T>
  void decodeRun(const uint8_t* src, size_t n, float* out) const;

  const Ping& ping_;
  bool swap_;
  float table_[256] = {};  ///< one-byte dtypes
};

/// The samples of `intensities` (8-bit scale, range-bin major) written in `dtype`
/// and byte order: the inverse of decodeIntensities up to the type's resolution.
/// Throws std::invalid_argument for an unknown dtype.
std::vector<uint8_t> encodeIntensities(const std::vector<float>& intensities, uint32_t dtype,
                                       bool big_endian);

}  // namespace sonar
}  // namespace hull_modelling
