#include "hull_modelling/frames/coverage.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <thread>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/cell_key.h"
#include "hull_modelling/common/json.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/mesh/colour.h"
#include "hull_modelling/mesh/ray_query.h"

namespace hull_modelling {
namespace frames {

std::string CoverageConfig::check() const {
  if (!(max_distance > 0)) return "max_distance must be positive";
  if (!(max_incidence > 0 && max_incidence <= M_PI / 2))
    return "max_incidence must be in (0, pi/2]";
  if (!(required_resolution > 0)) return "required_resolution must be positive";
  if (samples != 1 && samples != 4) return "samples must be 1 or 4";
  if (threads < 0) return "threads must not be negative";
  return "";
}

std::vector<CoverageView> coverageViews(const std::vector<Footprint>& footprints,
                                        const CameraModel& camera) {
  std::vector<CoverageView> views;
  views.reserve(footprints.size());
  for (const Footprint& f : footprints) {
    CoverageView v;
    v.hull_T_camera.linear() = f.camera_orientation.normalized().toRotationMatrix();
    v.hull_T_camera.translation() = f.camera_position;
    v.camera = camera;
    views.push_back(v);
  }
  return views;
}

size_t CoverageResult::trianglesSeen() const {
  return static_cast<size_t>(
      std::count_if(count.begin(), count.end(), [](uint32_t c) { return c > 0; }));
}

namespace {

struct Cell {
  uint32_t begin = 0, end = 0;  ///< range in the cell-sorted triangle order
  Eigen::Vector3f min, max;     ///< bounds of the samples of its triangles
};

/// The image's outline in undistorted pixels, with an inner rectangle (inside
/// for sure) and the outer one (its bounds).
struct ImageRegion {
  double umin, umax, vmin, vmax;         ///< outer
  double iumin, iumax, ivmin, ivmax;     ///< inner
  std::vector<Eigen::Vector2d> polygon;  ///< empty without distortion

  bool contains(double u, double v) const {
    if (u < umin || u > umax || v < vmin || v > vmax) return false;
    if (u >= iumin && u <= iumax && v >= ivmin && v <= ivmax) return true;
    bool inside = false;  // even-odd rule
    for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
      const Eigen::Vector2d& a = polygon[i];
      const Eigen::Vector2d& b = polygon[j];
      if ((a.y() > v) != (b.y() > v) && u < (b.x() - a.x()) * (v - a.y()) / (b.y() - a.y()) + a.x())
        inside = !inside;
    }
    return inside;
  }
};

ImageRegion imageRegion(const CameraModel& c) {
  ImageRegion r;
  const double w = c.width, h = c.height;
  r.umin = r.iumin = -0.5;
  r.umax = r.iumax = w - 0.5;
  r.vmin = r.ivmin = -0.5;
  r.vmax = r.ivmax = h - 0.5;
  if (c.model == DistortionModel::kNone) return r;
  constexpr int kPerEdge = 16;
  std::vector<Eigen::Vector2d> raw;
  for (int i = 0; i < kPerEdge; ++i) raw.emplace_back(-0.5 + w * i / kPerEdge, -0.5);
  for (int i = 0; i < kPerEdge; ++i) raw.emplace_back(w - 0.5, -0.5 + h * i / kPerEdge);
  for (int i = 0; i < kPerEdge; ++i) raw.emplace_back(w - 0.5 - w * i / kPerEdge, h - 0.5);
  for (int i = 0; i < kPerEdge; ++i) raw.emplace_back(-0.5, h - 0.5 - h * i / kPerEdge);
  r.polygon = c.undistort(raw);
  r.umin = r.vmin = std::numeric_limits<double>::infinity();
  r.umax = r.vmax = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& p : r.polygon) {
    r.umin = std::min(r.umin, p.x());
    r.umax = std::max(r.umax, p.x());
    r.vmin = std::min(r.vmin, p.y());
    r.vmax = std::max(r.vmax, p.y());
  }
  r.iumin = r.ivmin = -std::numeric_limits<double>::infinity();
  r.iumax = r.ivmax = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kPerEdge; ++i) {
    r.ivmin = std::max(r.ivmin, r.polygon[i].y());
    r.iumax = std::min(r.iumax, r.polygon[kPerEdge + i].x());
    r.ivmax = std::min(r.ivmax, r.polygon[2 * kPerEdge + i].y());
    r.iumin = std::max(r.iumin, r.polygon[3 * kPerEdge + i].x());
  }
  // A polygon too bent for an inner rectangle: every point takes the polygon test.
  if (!(r.iumin < r.iumax && r.ivmin < r.ivmax)) r.iumin = r.iumax = r.ivmin = r.ivmax = NAN;
  return r;
}

/// What one thread accumulates.
struct Accumulator {
  std::vector<uint32_t> count;
  std::vector<float> best;
  std::vector<uint8_t> seen;      ///< bit k: sample k seen
  std::vector<uint8_t> resolved;  ///< bit k: sample k seen at the required resolution
  size_t rays = 0;
  size_t views = 0, skipped = 0;
  explicit Accumulator(size_t n)
      : count(n, 0), best(n, std::numeric_limits<float>::infinity()), seen(n, 0), resolved(n, 0) {}
};

}  // namespace

struct CoverageMap::Impl {
  std::unique_ptr<mesh::RayQuery> rays;
  size_t triangles = 0;
  std::vector<uint32_t> order;           ///< triangle indices sorted by cell
  std::vector<Eigen::Vector3f> samples;  ///< samples * triangles, in `order`
  std::vector<Eigen::Vector3f> normals;  ///< unit, per triangle in `order`; zero when degenerate
  std::vector<float> radius;  ///< per triangle in `order`: of the samples about the centroid
  std::vector<double> area;   ///< per triangle (original index)
  std::vector<Cell> cells;
  double total_area = 0.0;
};

CoverageMap::CoverageMap(const common::TriangleMesh& mesh, const CoverageConfig& config)
    : config_(config), impl_(std::make_unique<Impl>()) {
  const std::string problem = config.check();
  if (!problem.empty()) throw std::invalid_argument("coverage: " + problem);
  if (mesh.triangles.empty()) throw std::invalid_argument("coverage: the mesh has no triangles");
  mesh.validate();
  Impl& m = *impl_;
  m.rays = std::make_unique<mesh::RayQuery>(mesh);
  const size_t n = mesh.triangles.size();
  m.triangles = n;
  const auto& v = mesh.vertices.points;
  std::vector<Eigen::Vector3f> centroid(n);
  m.area.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3i& t = mesh.triangles[i];
    const Eigen::Vector3d a = v[t[0]].cast<double>(), b = v[t[1]].cast<double>(),
                          c = v[t[2]].cast<double>();
    m.area[i] = 0.5 * (b - a).cross(c - a).norm();
    if (!std::isfinite(m.area[i])) m.area[i] = 0.0;
    m.total_area += m.area[i];
    centroid[i] = ((a + b + c) / 3.0).cast<float>();
  }
  const double mean_area = m.total_area / static_cast<double>(n);
  const double cell = std::clamp(std::sqrt(128.0 * mean_area), 0.05, 20.0);
  std::vector<uint64_t> keys(n);
  for (size_t i = 0; i < n; ++i) {
    keys[i] = centroid[i].allFinite() ? common::cellKey(centroid[i], cell) : ~uint64_t(0);
  }
  m.order.resize(n);
  std::iota(m.order.begin(), m.order.end(), 0u);
  std::stable_sort(m.order.begin(), m.order.end(),
                   [&](uint32_t a, uint32_t b) { return keys[a] < keys[b]; });
  const int s = config_.samples;
  m.samples.resize(n * s);
  m.normals.resize(n);
  m.radius.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const uint32_t i = m.order[j];
    const Eigen::Vector3i& t = mesh.triangles[i];
    const Eigen::Vector3f a = v[t[0]], b = v[t[1]], c = v[t[2]];
    const Eigen::Vector3f normal = (b - a).cross(c - a);
    const float length = normal.norm();
    m.normals[j] = length > 0 && std::isfinite(length) ? Eigen::Vector3f(normal / length)
                                                       : Eigen::Vector3f::Zero();
    if (s == 1) {
      m.samples[j] = centroid[i];
    } else {
      // Centroids of the four midpoint sub-triangles.
      m.samples[4 * j] = (4 * a + b + c) / 6;
      m.samples[4 * j + 1] = (a + 4 * b + c) / 6;
      m.samples[4 * j + 2] = (a + b + 4 * c) / 6;
      m.samples[4 * j + 3] = centroid[i];
    }
    float radius = 0;
    for (int k = 0; k < s; ++k)
      radius = std::max(radius, (m.samples[j * s + k] - centroid[i]).norm());
    // A little more, for the rounding of the bounds.
    m.radius[j] =
        std::isfinite(radius) ? 1.001f * radius + 1e-6f : std::numeric_limits<float>::infinity();
  }
  for (size_t j = 0; j < n;) {
    const uint64_t key = keys[m.order[j]];
    Cell c;
    c.begin = static_cast<uint32_t>(j);
    c.min = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    c.max = -c.min;
    for (; j < n && keys[m.order[j]] == key; ++j) {
      for (int k = 0; k < s; ++k) {
        c.min = c.min.cwiseMin(m.samples[j * s + k]);
        c.max = c.max.cwiseMax(m.samples[j * s + k]);
      }
    }
    c.end = static_cast<uint32_t>(j);
    if (key != ~uint64_t(0)) m.cells.push_back(c);
  }
}

CoverageMap::~CoverageMap() = default;

size_t CoverageMap::triangleCount() const { return impl_->triangles; }

const mesh::RayQuery& CoverageMap::rayQuery() const { return *impl_->rays; }

CoverageResult CoverageMap::compute(const std::vector<CoverageView>& views) const {
  const auto start = std::chrono::steady_clock::now();
  const Impl& m = *impl_;
  const size_t n = m.triangles;
  const int s = config_.samples;
  const float max_d2 = static_cast<float>(config_.max_distance * config_.max_distance);
  const float cos_max = static_cast<float>(std::cos(config_.max_incidence));
  const float required = static_cast<float>(config_.required_resolution);
  unsigned n_threads = config_.threads > 0 ? static_cast<unsigned>(config_.threads)
                                           : std::max(1u, std::thread::hardware_concurrency());
  n_threads = static_cast<unsigned>(std::max<size_t>(1, std::min<size_t>(n_threads, views.size())));

  std::vector<std::unique_ptr<Accumulator>> acc;
  for (unsigned t = 0; t < n_threads; ++t) acc.push_back(std::make_unique<Accumulator>(n));
  std::atomic<size_t> next{0};

  auto work = [&](Accumulator& a) {
    struct Candidate {
      uint32_t j;        ///< in `order`
      uint8_t seen;      ///< bit k: sample k in view
      uint8_t resolved;  ///< bit k: and at the required resolution
      float resolution;  ///< the best of its samples in view
    };
    std::vector<Candidate> candidates;
    std::vector<Eigen::Vector3f> targets;
    std::vector<uint8_t> blocked;
    for (size_t vi; (vi = next.fetch_add(1)) < views.size();) {
      const CoverageView& view = views[vi];
      if (!common::isRigid(view.hull_T_camera) || !view.camera.valid()) {
        ++a.skipped;
        continue;
      }
      ++a.views;
      const CameraModel& cam = view.camera;
      const ImageRegion region = imageRegion(cam);
      const Eigen::Matrix3f r = view.hull_T_camera.linear().cast<float>();
      const Eigen::Matrix3f rt = r.transpose();
      const Eigen::Vector3f o = view.hull_T_camera.translation().cast<float>();
      const float fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
      const float cx = static_cast<float>(cam.cx), cy = static_cast<float>(cam.cy);
      const float f_min = std::min(fx, fy);
      const float max_dist = static_cast<float>(config_.max_distance);
      // The inner rectangle of the image (empty when the distortion bends it too far).
      const bool has_inner = std::isfinite(region.iumin);
      const float inner_u0 = has_inner ? static_cast<float>(region.iumin) : 1.f;
      const float inner_u1 = has_inner ? static_cast<float>(region.iumax) : 0.f;
      const float inner_v0 = has_inner ? static_cast<float>(region.ivmin) : 1.f;
      const float inner_v1 = has_inner ? static_cast<float>(region.ivmax) : 0.f;
      // Side planes of the frustum (outer rectangle) and the image plane, as
      // world normals through the camera centre: inside where n . (p - o) >= 0.
      const float a0 = static_cast<float>((region.umin - cam.cx) / cam.fx);
      const float a1 = static_cast<float>((region.umax - cam.cx) / cam.fx);
      const float b0 = static_cast<float>((region.vmin - cam.cy) / cam.fy);
      const float b1 = static_cast<float>((region.vmax - cam.cy) / cam.fy);
      const Eigen::Vector3f planes[5] = {
          r * Eigen::Vector3f(1, 0, -a0), r * Eigen::Vector3f(-1, 0, a1),
          r * Eigen::Vector3f(0, 1, -b0), r * Eigen::Vector3f(0, -1, b1),
          r * Eigen::Vector3f(0, 0, 1)};
      candidates.clear();
      targets.clear();
      for (const Cell& c : m.cells) {
        // Nearest point of the box to the camera: beyond the range, skip.
        const Eigen::Vector3f nearest = o.cwiseMax(c.min).cwiseMin(c.max);
        if ((nearest - o).squaredNorm() > max_d2) continue;
        bool outside = false;
        for (const Eigen::Vector3f& p : planes) {
          const Eigen::Vector3f corner((p.x() >= 0 ? c.max.x() : c.min.x()),
                                       (p.y() >= 0 ? c.max.y() : c.min.y()),
                                       (p.z() >= 0 ? c.max.z() : c.min.z()));
          if (p.dot(corner - o) < 0) {
            outside = true;
            break;
          }
        }
        if (outside) continue;
        for (uint32_t j = c.begin; j < c.end; ++j) {
          const Eigen::Vector3f& normal = m.normals[j];
          // n . (p - o) is the same for every point of the triangle's plane.
          float side = normal.dot(m.samples[j * s] - o);
          if (config_.two_sided) side = -std::abs(side);
          if (!(side < 0)) continue;  // seen from behind, edge-on or degenerate
          Candidate cand{j, 0, 0, std::numeric_limits<float>::infinity()};
          // The centroid first: when the whole triangle (its samples lie within
          // radius[j] of it) is inside every limit, the samples need their
          // distances only (resolution = 1000 d^2 / (f (-side))).
          const Eigen::Vector3f dc = m.samples[j * s + s - 1] - o;
          const float rad = m.radius[j];
          const float dist_c = dc.norm();
          const Eigen::Vector3f qc = rt * dc;
          bool inside =
              dist_c + rad <= max_dist && -side >= cos_max * (dist_c + rad) && qc.z() > 2 * rad;
          if (inside) {
            const float uc = fx * qc.x() / qc.z() + cx, vc = fy * qc.y() / qc.z() + cy;
            // The samples' pixels lie within this many pixels of the centroid's.
            const float du = fx * rad * (1 + std::abs(qc.x()) / qc.z()) / (qc.z() - rad);
            const float dv = fy * rad * (1 + std::abs(qc.y()) / qc.z()) / (qc.z() - rad);
            inside = uc - du >= inner_u0 && uc + du <= inner_u1 && vc - dv >= inner_v0 &&
                     vc + dv <= inner_v1;
          }
          if (inside) {
            const float scale = 1000.f / (f_min * -side);
            for (int k = 0; k < s; ++k) {
              const float resolution = scale * (m.samples[j * s + k] - o).squaredNorm();
              cand.seen |= uint8_t(1u << k);
              if (resolution <= required) cand.resolved |= uint8_t(1u << k);
              cand.resolution = std::min(cand.resolution, resolution);
            }
            candidates.push_back(cand);
            targets.push_back(m.samples[j * s + s - 1]);
            continue;
          }
          if (dist_c - rad > max_dist) continue;
          for (int k = 0; k < s; ++k) {
            const Eigen::Vector3f& p = m.samples[j * s + k];
            const Eigen::Vector3f d = p - o;
            const float d2 = d.squaredNorm();
            if (d2 > max_d2) continue;
            const float dist = std::sqrt(d2);
            const float cos_inc = -side / dist;
            if (cos_inc < cos_max) continue;
            const Eigen::Vector3f q = rt * d;
            if (!(q.z() > 0)) continue;
            const float u = fx * q.x() / q.z() + cx;
            const float v = fy * q.y() / q.z() + cy;
            if (!region.contains(u, v)) continue;
            const float resolution = 1000.f * dist / (f_min * cos_inc);
            cand.seen |= uint8_t(1u << k);
            if (resolution <= required) cand.resolved |= uint8_t(1u << k);
            cand.resolution = std::min(cand.resolution, resolution);
          }
          if (cand.seen == 0) continue;
          candidates.push_back(cand);
          targets.push_back(m.samples[j * s + s - 1]);  // the centroid
        }
      }
      // Occlusion, once per triangle: the segment to its centroid, the last
      // few millimetres left out (the triangle's own surface).
      const float margin = 0.005f + 2.5e-4f * std::sqrt(max_d2);
      m.rays->occluded(o, targets, margin, &blocked);
      a.rays += targets.size();
      for (size_t i = 0; i < candidates.size(); ++i) {
        if (blocked[i]) continue;
        const Candidate& c = candidates[i];
        const uint32_t t = c.j;  // accumulated in cell order (near in memory), mapped back below
        ++a.count[t];
        a.best[t] = std::min(a.best[t], c.resolution);
        a.seen[t] |= c.seen;
        a.resolved[t] |= c.resolved;
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(work, std::ref(*acc[t]));
  work(*acc[0]);
  for (auto& t : pool) t.join();

  CoverageResult out;
  Accumulator& total = *acc[0];
  for (unsigned t = 1; t < n_threads; ++t) {
    const Accumulator& b = *acc[t];
    for (size_t i = 0; i < n; ++i) {
      total.count[i] += b.count[i];
      total.best[i] = std::min(total.best[i], b.best[i]);
      total.seen[i] |= b.seen[i];
      total.resolved[i] |= b.resolved[i];
    }
    total.rays += b.rays;
    total.views += b.views;
    total.skipped += b.skipped;
  }
  out.count.resize(n);
  out.best_resolution.resize(n);
  out.seen_fraction.resize(n);
  out.resolved_fraction.resize(n);
  out.total_area = m.total_area;
  for (size_t j = 0; j < n; ++j) {
    const uint32_t i = m.order[j];
    out.count[i] = total.count[j];
    out.best_resolution[i] = total.best[j];
    out.seen_fraction[i] = static_cast<float>(__builtin_popcount(total.seen[j])) / s;
    out.resolved_fraction[i] = static_cast<float>(__builtin_popcount(total.resolved[j])) / s;
    out.covered_area += m.area[i] * out.seen_fraction[i];
    out.resolved_area += m.area[i] * out.resolved_fraction[i];
  }
  out.required_resolution = config_.required_resolution;
  out.views = total.views;
  out.skipped_views = total.skipped;
  out.occlusion_rays = total.rays;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

common::TriangleMesh coverageMesh(const common::TriangleMesh& mesh, const CoverageResult& result,
                                  CoverageColour colour, uint32_t colour_max_count) {
  if (result.count.size() != mesh.triangles.size()) {
    throw std::invalid_argument("coverage mesh: the result has " +
                                std::to_string(result.count.size()) + " triangles, the mesh " +
                                std::to_string(mesh.triangles.size()));
  }
  mesh.validate();
  const size_t n = mesh.triangles.size();
  common::TriangleMesh out;
  out.vertices.frame_id = mesh.vertices.frame_id;
  out.vertices.points.resize(3 * n);
  out.vertices.colors.resize(3 * n);
  out.vertices.width = static_cast<uint32_t>(3 * n);
  out.triangles.resize(n);
  std::vector<float> count(3 * n), resolution(3 * n);
  const common::Rgb uncovered{150, 150, 150};
  const double max_count = std::max<uint32_t>(2, colour_max_count);
  for (size_t i = 0; i < n; ++i) {
    common::Rgb rgb = uncovered;
    const float res = result.best_resolution[i];
    if (result.count[i] > 0) {
      const double t = colour == CoverageColour::kCount
                           ? (result.count[i] - 1.0) / (max_count - 1.0)
                           : 1.0 - res / (2.0 * result.required_resolution);
      rgb = mesh::colourMap(mesh::ColourMap::kViridis, t);
    }
    for (int k = 0; k < 3; ++k) {
      const size_t at = 3 * i + k;
      out.vertices.points[at] = mesh.vertices.points[mesh.triangles[i][k]];
      out.vertices.colors[at] = rgb;
      count[at] = static_cast<float>(result.count[i]);
      resolution[at] = std::isfinite(res) ? res : std::numeric_limits<float>::quiet_NaN();
    }
    out.triangles[i] = Eigen::Vector3i(3 * i, 3 * i + 1, 3 * i + 2);
  }
  out.vertices.addScalar("coverage_count").values = std::move(count);
  out.vertices.addScalar("resolution_mm_per_px").values = std::move(resolution);
  return out;
}

void writeCoveragePly(const std::string& path, const common::TriangleMesh& mesh,
                      const CoverageResult& result, CoverageColour colour,
                      uint32_t colour_max_count) {
  common::writePly(path, coverageMesh(mesh, result, colour, colour_max_count));
}

void writeCoverageJson(const std::string& path, const CoverageResult& result,
                       const CoverageConfig& config) {
  common::JsonObject params;
  params.add("max_distance", config.max_distance)
      .add("max_incidence", config.max_incidence)
      .add("required_resolution_mm_per_px", config.required_resolution)
      .add("samples_per_triangle", config.samples)
      .add("two_sided", config.two_sided);
  const size_t seen = result.trianglesSeen();
  float best = std::numeric_limits<float>::infinity();
  for (float r : result.best_resolution) best = std::min(best, r);
  common::JsonObject root;
  root.add("triangles", static_cast<double>(result.count.size()))
      .add("triangles_seen", static_cast<double>(seen))
      .add("total_area", result.total_area)
      .add("covered_area", result.covered_area)
      .add("covered_share", result.coveredShare())
      .add("resolved_area", result.resolved_area)
      .add("resolved_share", result.resolvedShare())
      .add("best_resolution_mm_per_px", static_cast<double>(best))
      .add("views", static_cast<double>(result.views))
      .add("skipped_views", static_cast<double>(result.skipped_views))
      .add("occlusion_rays", static_cast<double>(result.occlusion_rays))
      .add("seconds", result.seconds)
      .add("parameters", params);
  const std::string text = root.dump() + "\n";
  common::writeFileAtomically(
      path, [&](std::ostream& out) { out << text; }, false);
}

}  // namespace frames
}  // namespace hull_modelling
