#pragma once

// Colour maps and distances to a reference model, for colouring mesh vertices.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace mesh {

enum class ColourMap {
  kViridis,  ///< matplotlib's viridis: dark blue, teal, green, yellow
  kTurbo,    ///< Google's turbo (polynomial fit): blue, cyan, green, yellow, red
  kGrey,     ///< black to white
};

/// "viridis", "turbo" or "grey"; throws std::invalid_argument naming the choices.
ColourMap parseColourMap(const std::string& name);
std::string toString(ColourMap map);

/// The colour of t in [0, 1] (clamped; NaN gives the colour of 0).
common::Rgb colourMap(ColourMap map, double t);

/// Distances from points to a reference model: exact point-to-triangle distances
/// for a mesh (mesh::ClosestPointQuery), nearest-point distances for a cloud
/// (k-d tree). Queries are thread-safe.
class DistanceReference {
 public:
  /// Throws std::invalid_argument when the mesh has no triangles.
  static DistanceReference fromMesh(const common::TriangleMesh& mesh);
  /// Uses the valid points; throws std::invalid_argument when there are none.
  static DistanceReference fromCloud(const common::PointCloud& cloud);
  /// A PLY with faces is a mesh; a PLY without faces or a PCD is a cloud.
  /// Throws IoError or FormatError naming the file.
  static DistanceReference load(const std::string& path);

  DistanceReference(DistanceReference&&) noexcept;
  DistanceReference& operator=(DistanceReference&&) noexcept;
  ~DistanceReference();

  /// Distance of each point (m); infinity for a non-finite point.
  std::vector<double> distances(const std::vector<Eigen::Vector3f>& points) const;
  bool isMesh() const;

 private:
  struct Impl;
  explicit DistanceReference(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace mesh
}  // namespace hull_modelling
