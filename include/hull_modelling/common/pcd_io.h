#pragma once

#include <string>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace common {

/// Reads a PCD file (v0.7 and earlier; DATA ascii, binary or binary_compressed).
/// Fields map to attributes as in decodePoints(); WIDTH x HEIGHT is kept.
/// Throws IoError or FormatError naming the file and the problem.
PointCloud readPcd(const std::string& path);

/// Writes a binary PCD v0.7 file atomically: the fields of layoutFor(cloud), with
/// colours as a packed float "rgb" (PCL's convention) and gaps as "_" padding
/// fields; WIDTH x HEIGHT is kept. Throws IoError or FormatError.
void writePcd(const std::string& path, const PointCloud& cloud);

/// Decompresses an LZF block (as used by PCD binary_compressed) into exactly
/// `out_size` bytes; throws FormatError when the block is corrupt.
std::vector<uint8_t> lzfDecompress(const uint8_t* in, size_t in_size, size_t out_size);

}  // namespace common
}  // namespace hull_modelling
