#pragma once

#include <string>

#include "hull_modelling/common/file_path.h"
#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace common {

/// Reads the points of a .ply (vertices) or .pcd file, chosen by extension.
/// Throws IoError or FormatError.
PointCloud readCloud(const std::string& path);

}  // namespace common
}  // namespace hull_modelling
