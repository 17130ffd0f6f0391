#include "hull_modelling/leica/conversion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include <Eigen/Geometry>

#include "parallel.h"

namespace hull_modelling {
namespace leica {

namespace {

template <typename T>
void appendOrDrop(std::vector<T>* a, const std::vector<T>& b) {
  if (a->empty() || b.empty()) {
    a->clear();
  } else {
    a->insert(a->end(), b.begin(), b.end());
  }
}

// Appends b to a, keeping the attributes both have.
void appendCloud(common::PointCloud* a, const common::PointCloud& b) {
  if (a->empty()) {
    const std::string frame = a->frame_id;
    const double stamp = a->stamp;
    *a = b;
    a->frame_id = frame;
    a->stamp = stamp;
    a->width = static_cast<uint32_t>(a->size());
    a->height = 1;
    return;
  }
  if (b.empty()) return;
  a->points.insert(a->points.end(), b.points.begin(), b.points.end());
  appendOrDrop(&a->normals, b.normals);
  appendOrDrop(&a->colors, b.colors);
  appendOrDrop(&a->intensity, b.intensity);
  appendOrDrop(&a->time, b.time);
  appendOrDrop(&a->reflectivity, b.reflectivity);
  appendOrDrop(&a->ring, b.ring);
  appendOrDrop(&a->ambient, b.ambient);
  appendOrDrop(&a->range_mm, b.range_mm);
  std::vector<common::ScalarField> kept;
  for (common::ScalarField& s : a->scalars) {
    if (const common::ScalarField* other = b.scalar(s.name)) {
      s.values.insert(s.values.end(), other->values.begin(), other->values.end());
      kept.push_back(std::move(s));
    }
  }
  a->scalars = std::move(kept);
  a->width = static_cast<uint32_t>(a->size());
  a->height = 1;
}

bool isValidPoint(const Eigen::Vector3f& p) { return p.allFinite() && !p.isZero(0.f); }

// Point index of each grid position: a dense table when the grid is compact
// enough, a hash map otherwise.
class GridIndex {
 public:
  explicit GridIndex(const ScanPoints& points) {
    size_t valid = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      if (!isValidPoint(points.xyz[i])) continue;
      ++valid;
      min_h_ = std::min<int>(min_h_, points.h_index[i]);
      max_h_ = std::max<int>(max_h_, points.h_index[i]);
      min_v_ = std::min<int>(min_v_, points.v_index[i]);
      max_v_ = std::max<int>(max_v_, points.v_index[i]);
    }
    if (valid == 0) return;
    width_ = static_cast<size_t>(max_h_ - min_h_ + 1);
    const size_t cells = width_ * static_cast<size_t>(max_v_ - min_v_ + 1);
    dense_ = cells <= std::max<size_t>(4 * valid, 1 << 20);
    if (dense_) table_.assign(cells, kNone);
    for (size_t i = 0; i < points.size(); ++i) {
      if (!isValidPoint(points.xyz[i])) continue;
      const int h = points.h_index[i], v = points.v_index[i];
      if (dense_) {
        int64_t& slot = table_[cell(h, v)];
        if (slot == kNone) slot = static_cast<int64_t>(i);
      } else {
        map_.emplace(key(h, v), static_cast<int64_t>(i));
      }
    }
  }

  /// The point at (h, v), or -1.
  int64_t at(int h, int v) const {
    if (h < min_h_ || h > max_h_ || v < min_v_ || v > max_v_) return kNone;
    if (dense_) return table_[cell(h, v)];
    const auto found = map_.find(key(h, v));
    return found == map_.end() ? kNone : found->second;
  }

  static constexpr int64_t kNone = -1;

 private:
  size_t cell(int h, int v) const {
    return static_cast<size_t>(v - min_v_) * width_ + static_cast<size_t>(h - min_h_);
  }
  static uint32_t key(int h, int v) { return static_cast<uint32_t>(v) << 16 | h; }

  int min_h_ = std::numeric_limits<int>::max(), max_h_ = -1;
  int min_v_ = std::numeric_limits<int>::max(), max_v_ = -1;
  size_t width_ = 0;
  bool dense_ = true;
  std::vector<int64_t> table_;
  std::unordered_map<uint32_t, int64_t> map_;
};

}  // namespace

namespace {

// Sizes `cloud` for n points with the attributes of a scan.
void allocateCloud(size_t n, bool colour, common::PointCloud* cloud) {
  cloud->width = static_cast<uint32_t>(n);
  cloud->height = 1;
  sizeForOutput(&cloud->points, n);
  sizeForOutput(&cloud->intensity, n);
  cloud->scalars.assign(3, common::ScalarField{});
  cloud->scalars[0].name = "snr";
  cloud->scalars[1].name = "h_index";
  cloud->scalars[2].name = "v_index";
  for (common::ScalarField& s : cloud->scalars) sizeForOutput(&s.values, n);
  if (colour) sizeForOutput(&cloud->colors, n);
}

// Writes the scan points at `indices` (all points when null) to the cloud from
// index `at` on, shifted by `offset`.
void fillCloud(const ScanPoints& p, const Eigen::Vector3d& offset,
               const std::vector<size_t>* indices, size_t at, common::PointCloud* cloud) {
  const size_t n = indices ? indices->size() : p.size();
  const bool colour = !cloud->colors.empty() && p.hasColour();
  Eigen::Vector3f* points = cloud->points.data() + at;
  float* intensity = cloud->intensity.data() + at;
  float* snr = cloud->scalars[0].values.data() + at;
  float* h_index = cloud->scalars[1].values.data() + at;
  float* v_index = cloud->scalars[2].values.data() + at;
  common::Rgb* colors = colour ? cloud->colors.data() + at : nullptr;
  parallelRanges(n, threadsFor(n), [&](size_t begin, size_t end, size_t) {
    for (size_t k = begin; k < end; ++k) {
      const size_t i = indices ? (*indices)[k] : k;
      points[k] = (p.xyz[i].cast<double>() + offset).cast<float>();
      intensity[k] = p.intensity[i];
      snr[k] = p.snr[i];
      h_index[k] = p.h_index[i];
      v_index[k] = p.v_index[i];
      if (colors) colors[k] = p.colors[i];
    }
  });
}

}  // namespace

common::PointCloud toPointCloud(const ScanPoints& points, const Eigen::Vector3d& setup_origin,
                                const Eigen::Vector3d& frame_origin) {
  points.validate();
  common::PointCloud cloud;
  allocateCloud(points.size(), points.hasColour(), &cloud);
  fillCloud(points, setup_origin - frame_origin, nullptr, 0, &cloud);
  return cloud;
}

common::PointCloud mergedCloud(const Export& data, const Eigen::Vector3d& frame_origin) {
  size_t n = 0;
  bool colour = true, first = true;
  double stamp = 0.0;
  for (const InstrumentSetup& setup : data.setups) {
    for (const Scan& scan : setup.scans) {
      if (scan.points.empty()) continue;
      scan.points.validate();
      if (first) stamp = scan.start_time;
      first = false;
      n += scan.points.size();
      colour = colour && scan.points.hasColour();
    }
  }
  common::PointCloud merged;
  allocateCloud(n, colour && n > 0, &merged);
  merged.stamp = stamp;
  size_t at = 0;
  for (const InstrumentSetup& setup : data.setups) {
    for (const Scan& scan : setup.scans) {
      if (scan.points.empty()) continue;
      fillCloud(scan.points, setup.origin() - frame_origin, nullptr, at, &merged);
      at += scan.points.size();
    }
  }
  return merged;
}

common::TriangleMesh gridMesh(const ScanPoints& points, const Eigen::Vector3d& setup_origin,
                              const Eigen::Vector3d& frame_origin, const GridMeshConfig& config) {
  points.validate();
  const GridIndex grid(points);
  std::vector<Eigen::Vector3i> triangles;
  triangles.reserve(2 * points.size());
  std::vector<float> ranges(points.size());
  for (size_t i = 0; i < points.size(); ++i) ranges[i] = points.xyz[i].norm();
  auto tryTriangle = [&](int64_t a, int64_t b, int64_t c) {
    const double ra = ranges[a], rb = ranges[b], rc = ranges[c];
    const double lo = std::min({ra, rb, rc}), hi = std::max({ra, rb, rc});
    if (hi - lo > config.max_range_step + config.max_range_step_ratio * lo) return;
    const Eigen::Vector3f& pa = points.xyz[a];
    const Eigen::Vector3f normal = (points.xyz[b] - pa).cross(points.xyz[c] - pa);
    if (!(normal.squaredNorm() > 0.f)) return;  // degenerate
    const Eigen::Vector3f centre = (pa + points.xyz[b] + points.xyz[c]) / 3.f;
    // Face the instrument, which sits at the setup origin.
    if (normal.dot(centre) > 0.f) std::swap(b, c);
    triangles.emplace_back(static_cast<int>(a), static_cast<int>(b), static_cast<int>(c));
  };
  auto cellAt = [&](int h, int v) {
    const int64_t a = grid.at(h, v), b = grid.at(h + 1, v);
    const int64_t c = grid.at(h, v + 1), d = grid.at(h + 1, v + 1);
    const int present = (a >= 0) + (b >= 0) + (c >= 0) + (d >= 0);
    if (present < 3) return;
    if (present == 4) {
      tryTriangle(a, b, d);
      tryTriangle(a, d, c);
    } else if (a < 0) {
      tryTriangle(b, d, c);
    } else if (b < 0) {
      tryTriangle(a, d, c);
    } else if (c < 0) {
      tryTriangle(a, b, d);
    } else {
      tryTriangle(a, b, c);
    }
  };
  for (size_t i = 0; i < points.size(); ++i) {
    if (!isValidPoint(points.xyz[i])) continue;
    const int h = points.h_index[i], v = points.v_index[i];
    if (grid.at(h, v) != static_cast<int64_t>(i)) continue;  // a duplicate grid position
    cellAt(h, v);                                            // as the first corner
    if (h > 0 && grid.at(h - 1, v) < 0) cellAt(h - 1, v);    // as the second, first missing
  }

  // Keep the connected points only.
  std::vector<int> remap(points.size(), -1);
  std::vector<size_t> used;
  used.reserve(points.size());
  for (Eigen::Vector3i& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      int& r = remap[static_cast<size_t>(t[k])];
      if (r < 0) {
        r = static_cast<int>(used.size());
        used.push_back(static_cast<size_t>(t[k]));
      }
      t[k] = r;
    }
  }
  common::TriangleMesh mesh;
  allocateCloud(used.size(), points.hasColour(), &mesh.vertices);
  fillCloud(points, setup_origin - frame_origin, &used, 0, &mesh.vertices);
  mesh.triangles = std::move(triangles);
  return mesh;
}

void appendMesh(common::TriangleMesh* mesh, const common::TriangleMesh& part) {
  const int base = static_cast<int>(mesh->vertices.size());
  appendCloud(&mesh->vertices, part.vertices);
  for (const Eigen::Vector3i& t : part.triangles) {
    mesh->triangles.push_back(t + Eigen::Vector3i::Constant(base));
  }
}

}  // namespace leica
}  // namespace hull_modelling
