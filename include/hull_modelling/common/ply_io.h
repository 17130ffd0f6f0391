#pragma once

#include <string>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace common {

enum class PlyFormat { kBinaryLittleEndian, kAscii };

/// Reads a PLY file (ascii, binary_little_endian or binary_big_endian).
/// Vertex properties x y z (float or double), nx ny nz, red green blue (uchar),
/// intensity, time, reflectivity, ring, ambient and range go to the matching
/// attributes; any other vertex property becomes a scalar field. Faces
/// (vertex_indices or vertex_index lists) are fan-triangulated; other elements are
/// skipped. Throws IoError or FormatError naming the file and the problem.
TriangleMesh readPly(const std::string& path);

/// Writes vertices with every attribute they have, and the triangles, atomically
/// (a temporary file renamed into place). Throws IoError or FormatError.
void writePly(const std::string& path, const TriangleMesh& mesh,
              PlyFormat format = PlyFormat::kBinaryLittleEndian);
void writePly(const std::string& path, const PointCloud& cloud,
              PlyFormat format = PlyFormat::kBinaryLittleEndian);

}  // namespace common
}  // namespace hull_modelling
