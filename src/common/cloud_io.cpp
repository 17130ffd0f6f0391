#include "hull_modelling/common/cloud_io.h"

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/file_path.h"
#include "hull_modelling/common/pcd_io.h"
#include "hull_modelling/common/ply_io.h"

namespace hull_modelling {
namespace common {

PointCloud readCloud(const std::string& path) {
  const std::string ext = fileExtension(path);
  if (ext == ".ply") return readPly(path).vertices;
  if (ext == ".pcd") return readPcd(path);
  throw FormatError(path + ": unknown cloud format '" + ext + "' (expected .ply or .pcd)");
}

}  // namespace common
}  // namespace hull_modelling
