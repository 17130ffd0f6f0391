#include "hull_modelling/common/cloud_io.h"

#include <algorithm>
#include <cctype>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/pcd_io.h"
#include "hull_modelling/common/ply_io.h"

namespace hull_modelling {
namespace common {

std::string fileExtension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

PointCloud readCloud(const std::string& path) {
  const std::string ext = fileExtension(path);
  if (ext == ".ply") return readPly(path).vertices;
  if (ext == ".pcd") return readPcd(path);
  throw FormatError(path + ": unknown cloud format '" + ext + "' (expected .ply or .pcd)");
}

}  // namespace common
}  // namespace hull_modelling
