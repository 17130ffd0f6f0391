#pragma once

// Scans as core clouds and meshes.

#include <string>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/leica/export.h"

namespace hull_modelling {
namespace leica {

/// A scan as a cloud in the frame whose origin is the global point `frame_origin`
/// (for instance Export::defaultOrigin()): each point is its setup offset plus
/// its stored position, summed in double and then rounded to float32. The cloud
/// is unorganized and carries intensity, the scalar fields "snr", "h_index" and
/// "v_index", and colours when the scan has them.
common::PointCloud toPointCloud(const ScanPoints& points, const Eigen::Vector3d& setup_origin,
                                const Eigen::Vector3d& frame_origin);

/// Every loaded scan of the export in one cloud (colours only if all have them).
common::PointCloud mergedCloud(const Export& data, const Eigen::Vector3d& frame_origin);

struct GridMeshConfig {
  /// Neighbours are connected when their ranges differ by at most
  /// max_range_step + max_range_step_ratio * (the smaller range).
  double max_range_step = 0.1;         ///< metres
  double max_range_step_ratio = 0.05;  ///< per metre of range
};

/// Connects the grid neighbours of one scan: each grid cell (h, v), (h+1, v),
/// (h, v+1), (h+1, v+1) gives the triangles (h,v)-(h+1,v)-(h+1,v+1) and
/// (h,v)-(h+1,v+1)-(h,v+1), or the one triangle of its three points when one
/// is missing; a triangle is dropped where two of its ranges (distances from
/// the setup origin) differ by more than the config allows. Triangles face the
/// instrument. The vertices are the connected points, as toPointCloud() gives
/// them. Duplicate grid positions keep their first point.
common::TriangleMesh gridMesh(const ScanPoints& points, const Eigen::Vector3d& setup_origin,
                              const Eigen::Vector3d& frame_origin,
                              const GridMeshConfig& config = {});

/// Appends `part` to `mesh` (attributes kept where both have them).
void appendMesh(common::TriangleMesh* mesh, const common::TriangleMesh& part);

}  // namespace leica
}  // namespace hull_modelling
