#pragma once

// Meshes as messages: rviz TRIANGLE_LIST markers (three points per triangle, one
// colour per point) and shape_msgs/Mesh (shared vertices, no colours).

#include <shape_msgs/Mesh.h>
#include <std_msgs/ColorRGBA.h>
#include <visualization_msgs/Marker.h>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/tsdf/mesher.h"

namespace hull_modelling {
namespace conversions {

/// Fills the geometry of a TRIANGLE_LIST marker (type, action ADD, identity pose,
/// unit scale, points, colors); header, ns and id are left to the caller.
/// Per-vertex colours are used when the mesh has them, `colour` otherwise; the
/// alpha of `colour` applies to every point. Throws common::FormatError for a
/// triangle that refers to a missing vertex or colours that do not match the
/// vertices.
void toMarker(const tsdf::BlockMesh& mesh, const std_msgs::ColorRGBA& colour,
              visualization_msgs::Marker* marker);
void toMarker(const common::TriangleMesh& mesh, const std_msgs::ColorRGBA& colour,
              visualization_msgs::Marker* marker);

/// The mesh with its shared vertices. Throws common::FormatError as toMarker().
shape_msgs::Mesh toShapeMsg(const tsdf::BlockMesh& mesh);
shape_msgs::Mesh toShapeMsg(const common::TriangleMesh& mesh);

/// The mesh of a shape_msgs/Mesh (in the frame it was published for: the
/// tsdf_mapper's ~mesh is in its world_frame). Throws common::FormatError for a
/// triangle that refers to a missing vertex or a non-finite vertex.
common::TriangleMesh fromShapeMsg(const shape_msgs::Mesh& msg);

/// A colour from components in [0, 1].
std_msgs::ColorRGBA colourRgba(float r, float g, float b, float a = 1.0f);

}  // namespace conversions
}  // namespace hull_modelling
