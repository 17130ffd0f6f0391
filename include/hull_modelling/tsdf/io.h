#pragma once

// Saving and loading a TSDF layer, so that mapping can resume.
//
// Format (version 1), all numbers little endian, no padding:
//   char[8]  magic "HMTSDF\0\1"
//   uint32   version (1)
//   float32  voxel size, m
//   uint32   voxels per block side (n)
//   uint64   block count
//   per block, in increasing (x, y, z) block index order:
//     int32 x 3   block index
//     n^3 voxels, x fastest then y then z, each:
//       float32 distance, float32 weight, float32 intensity, uint8 r, g, b  (15 bytes)

#include <string>

#include "hull_modelling/tsdf/layer.h"

namespace hull_modelling {
namespace tsdf {

/// Writes the layer atomically (temporary file renamed over `path`). Throws
/// common::IoError when the file cannot be written.
void saveLayer(const std::string& path, const TsdfLayer& layer);

/// Reads a layer written by saveLayer; every loaded block is flagged updated
/// for every consumer.
/// Throws common::IoError when the file cannot be read and common::FormatError,
/// naming the reason, for a wrong magic or version, impossible sizes, a
/// duplicate block, non-finite or negative values, or a truncated file.
TsdfLayer loadLayer(const std::string& path);

}  // namespace tsdf
}  // namespace hull_modelling
