#pragma once

// SDB scan files of a Leica total station export: a header, then fixed-size
// little-endian point records. The header content is unknown and ignored.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace leica {

/// The record layouts seen in exports. Every record starts with float32 x, y, z,
/// uint16 intensity, snr, horizontal and vertical grid index (20 bytes).
enum class SdbLayout {
  kHeader520Record20,     ///< 520-byte header, 20-byte records, no colour
  kHeader504Record20,     ///< 504-byte header, 20-byte records, no colour
  kHeader520Record23Rgb,  ///< 520-byte header, records followed by uint8 R G B
  kHeader520Record24Rgb,  ///< as kHeader520Record23Rgb, padded to 24 bytes
};

size_t sdbHeaderBytes(SdbLayout layout);
size_t sdbRecordBytes(SdbLayout layout);
bool sdbHasColour(SdbLayout layout);
/// "520+20", "504+20", "520+23 rgb", "520+24 rgb".
std::string toString(SdbLayout layout);

/// The points of one scan as stored. x y z are metres relative to the setup
/// origin (the station raised by the instrument height), along the global axes
/// east, north, up. Every vector holds one value per point, except `colors`,
/// which is empty for a scan without colour.
struct ScanPoints {
  std::vector<Eigen::Vector3f> xyz;
  std::vector<uint16_t> intensity;
  std::vector<uint16_t> snr;
  std::vector<uint16_t> h_index;  ///< grid column
  std::vector<uint16_t> v_index;  ///< grid row
  std::vector<common::Rgb> colors;

  size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool hasColour() const { return !colors.empty(); }
  /// n points, with or without colour (positions uninitialised, the rest zero).
  void resize(size_t n, bool colour);
  /// Adds a point; `colour` must be given exactly when the scan has colour.
  void push_back(const Eigen::Vector3f& p, uint16_t intensity_value, uint16_t snr_value, uint16_t h,
                 uint16_t v, const std::optional<common::Rgb>& colour = std::nullopt);
  /// Throws FormatError when the vectors disagree in size.
  void validate() const;
};

/// Picks the layout of an SDB file of `file_size` bytes: the header plus a whole
/// number of records. `colour` is the XML's colour or panorama flag (nullopt when
/// the XML has none) and `expected_points` the point count the XML declares, if
/// any. Throws FormatError, prefixed by `name`, when the file is shorter than a
/// header ("truncated"), when no layout fits the size ("wrong size"), when only
/// layouts that contradict the flag or the count fit ("inconsistent"), or when
/// several layouts fit with different point counts ("ambiguous").
SdbLayout chooseSdbLayout(uint64_t file_size, std::optional<bool> colour,
                          std::optional<uint64_t> expected_points, const std::string& name);

/// Decodes a whole SDB file held in memory, whose size must be the header plus a
/// whole number of records of `layout`; nothing past `size` is read. Throws
/// FormatError (prefixed by `name`) on a wrong size or a record with a NaN or
/// infinite coordinate.
ScanPoints decodeSdb(const uint8_t* data, size_t size, SdbLayout layout, const std::string& name);

struct SdbFile {
  SdbLayout layout = SdbLayout::kHeader520Record20;
  ScanPoints points;
};

/// Reads an SDB file through a read-only memory map (streamed reads for pipes
/// and files that cannot be mapped), choosing the layout as chooseSdbLayout().
/// The file must not shrink while it is read. Throws IoError when the file
/// cannot be opened or read, FormatError as above.
SdbFile readSdb(const std::string& path, std::optional<bool> colour = std::nullopt,
                std::optional<uint64_t> expected_points = std::nullopt);

/// The bytes of an SDB file: a header (zero except for a short tag) and the
/// records. Throws FormatError when the points are inconsistent or their colour
/// does not match the layout.
std::vector<uint8_t> encodeSdb(const ScanPoints& points, SdbLayout layout);
/// Writes encodeSdb() atomically. Throws IoError or FormatError.
void writeSdb(const std::string& path, const ScanPoints& points, SdbLayout layout);

}  // namespace leica
}  // namespace hull_modelling
