#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace hull_modelling {
namespace common {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
};

/// A named per-point value that has no dedicated member (written to PLY as float).
struct ScalarField {
  std::string name;
  std::vector<float> values;
};

/// A point buffer, organized (height > 1, row-major, width columns) or not (height 1).
///
/// Invalid returns are kept in place as NaN points so that the row/column structure
/// survives. Every optional attribute is either empty or holds one value per point.
/// The lidar attributes follow ouster-ros: intensity, time since `stamp`,
/// reflectivity, ring (beam index), ambient (near-IR) and range in millimetres.
struct PointCloud {
  double stamp = 0.0;    ///< seconds; for a sweep, the time of its first column
  std::string frame_id;  ///< empty when unknown
  uint32_t width = 0;    ///< points per row
  uint32_t height = 1;   ///< rows

  std::vector<Eigen::Vector3f> points;

  std::vector<Eigen::Vector3f> normals;
  std::vector<Rgb> colors;
  std::vector<float> intensity;
  std::vector<double> time;  ///< seconds after `stamp`
  std::vector<uint16_t> reflectivity;
  std::vector<uint16_t> ring;
  std::vector<uint16_t> ambient;
  std::vector<uint32_t> range_mm;
  std::vector<ScalarField> scalars;

  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool isOrganized() const { return height > 1; }

  /// True for a real return: finite and not at the origin.
  bool isValid(size_t i) const {
    const Eigen::Vector3f& p = points[i];
    return p.allFinite() && !(p.x() == 0.f && p.y() == 0.f && p.z() == 0.f);
  }
  size_t countValid() const;

  /// Resizes to n unorganized points (height 1), keeping no attributes.
  void resize(size_t n);
  /// Adds a point with no attributes; only valid while no attribute is set.
  void push_back(const Eigen::Vector3f& p);

  /// The scalar field of that name, or nullptr.
  const ScalarField* scalar(const std::string& name) const;
  /// The scalar field of that name, added if missing. The reference is valid
  /// only until the next addScalar() (the fields live in a vector).
  ScalarField& addScalar(const std::string& name);

  /// Throws FormatError when width * height or an attribute size disagrees with size().
  void validate() const;

  /// A new cloud with the points at `indices` and all their attributes (unorganized).
  PointCloud select(const std::vector<size_t>& indices) const;
  /// The valid points only (unorganized).
  PointCloud validOnly() const;
};

/// A triangle mesh: vertices with their attributes, and vertex-index triples.
struct TriangleMesh {
  PointCloud vertices;
  std::vector<Eigen::Vector3i> triangles;

  /// Throws FormatError when a triangle refers to a vertex that does not exist.
  void validate() const;
};

}  // namespace common
}  // namespace hull_modelling
