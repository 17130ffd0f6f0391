#include "hull_modelling/common/point_cloud.h"

#include <limits>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace common {

namespace {

template <typename T>
void checkSize(const std::vector<T>& v, size_t n, const char* name) {
  if (!v.empty() && v.size() != n) {
    throw FormatError(std::string("point cloud attribute '") + name + "' has " +
                      std::to_string(v.size()) + " values for " + std::to_string(n) + " points");
  }
}

template <typename T>
void selectInto(const std::vector<T>& from, const std::vector<size_t>& indices,
                std::vector<T>* to) {
  if (from.empty()) return;
  to->reserve(indices.size());
  for (size_t i : indices) to->push_back(from[i]);
}

}  // namespace

size_t PointCloud::countValid() const {
  size_t n = 0;
  for (size_t i = 0; i < points.size(); ++i) n += isValid(i) ? 1 : 0;
  return n;
}

void PointCloud::resize(size_t n) {
  PointCloud fresh;
  fresh.stamp = stamp;
  fresh.frame_id = frame_id;
  *this = std::move(fresh);
  points.resize(n, Eigen::Vector3f::Zero());
  width = static_cast<uint32_t>(n);
  height = 1;
}

void PointCloud::push_back(const Eigen::Vector3f& p) {
  points.push_back(p);
  width = static_cast<uint32_t>(points.size());
  height = 1;
}

const ScalarField* PointCloud::scalar(const std::string& name) const {
  for (const ScalarField& s : scalars) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

ScalarField& PointCloud::addScalar(const std::string& name) {
  for (ScalarField& s : scalars) {
    if (s.name == name) return s;
  }
  scalars.push_back(ScalarField{name, {}});
  return scalars.back();
}

void PointCloud::validate() const {
  const size_t n = points.size();
  if (static_cast<size_t>(width) * height != n) {
    throw FormatError("point cloud is " + std::to_string(width) + " x " + std::to_string(height) +
                      " but holds " + std::to_string(n) + " points");
  }
  checkSize(normals, n, "normals");
  checkSize(colors, n, "colors");
  checkSize(intensity, n, "intensity");
  checkSize(time, n, "time");
  checkSize(reflectivity, n, "reflectivity");
  checkSize(ring, n, "ring");
  checkSize(ambient, n, "ambient");
  checkSize(range_mm, n, "range");
  for (const ScalarField& s : scalars) {
    if (s.values.size() != n) checkSize(s.values, n, s.name.c_str());
  }
}

PointCloud PointCloud::select(const std::vector<size_t>& indices) const {
  PointCloud out;
  out.stamp = stamp;
  out.frame_id = frame_id;
  out.width = static_cast<uint32_t>(indices.size());
  out.height = 1;
  selectInto(points, indices, &out.points);
  selectInto(normals, indices, &out.normals);
  selectInto(colors, indices, &out.colors);
  selectInto(intensity, indices, &out.intensity);
  selectInto(time, indices, &out.time);
  selectInto(reflectivity, indices, &out.reflectivity);
  selectInto(ring, indices, &out.ring);
  selectInto(ambient, indices, &out.ambient);
  selectInto(range_mm, indices, &out.range_mm);
  for (const ScalarField& s : scalars) {
    ScalarField& o = out.addScalar(s.name);
    selectInto(s.values, indices, &o.values);
  }
  return out;
}

PointCloud PointCloud::validOnly() const {
  std::vector<size_t> indices;
  indices.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    if (isValid(i)) indices.push_back(i);
  }
  return select(indices);
}

void TriangleMesh::validate() const {
  vertices.validate();
  const int n = static_cast<int>(vertices.size());
  for (size_t i = 0; i < triangles.size(); ++i) {
    const Eigen::Vector3i& t = triangles[i];
    if (t.minCoeff() < 0 || t.maxCoeff() >= n) {
      throw FormatError("triangle " + std::to_string(i) + " refers to a vertex outside [0, " +
                        std::to_string(n) + ")");
    }
  }
}

}  // namespace common
}  // namespace hull_modelling
