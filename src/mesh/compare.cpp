#include "hull_modelling/mesh/compare.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <Eigen/SVD>

#include "hull_modelling/common/timing.h"

namespace hull_modelling {
namespace mesh {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::AlignedBox3d grown(const Eigen::AlignedBox3d& box, double margin) {
  if (box.isEmpty()) return box;
  const Eigen::Vector3d m = Eigen::Vector3d::Constant(margin);
  return Eigen::AlignedBox3d(box.min() - m, box.max() + m);
}

std::vector<double> parseNumbers(const std::string& text, const std::string& what) {
  std::vector<double> out;
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const size_t b = item.find_first_not_of(" \t");
    const size_t e = item.find_last_not_of(" \t");
    item = b == std::string::npos ? "" : item.substr(b, e - b + 1);
    if (item.empty()) throw std::invalid_argument(what + ": empty value in '" + text + "'");
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(item.c_str(), &end);
    if (end != item.c_str() + item.size() || errno == ERANGE || !std::isfinite(v)) {
      throw std::invalid_argument(what + ": '" + item + "' is not a finite number");
    }
    out.push_back(v);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

ThresholdStats statsOfPrefix(const std::vector<double>& sorted, size_t k, double threshold) {
  ThresholdStats s;
  s.threshold = threshold;
  s.kept = k;
  s.fraction = sorted.empty() ? 0.0 : static_cast<double>(k) / static_cast<double>(sorted.size());
  if (k == 0) return s;
  double sum = 0.0, sum_squared = 0.0;
  for (size_t i = 0; i < k; ++i) {
    sum += sorted[i];
    sum_squared += sorted[i] * sorted[i];
  }
  s.mean = sum / static_cast<double>(k);
  double var = 0.0;
  for (size_t i = 0; i < k; ++i) var += (sorted[i] - s.mean) * (sorted[i] - s.mean);
  s.stddev = std::sqrt(var / static_cast<double>(k));
  s.median = sorted[(k - 1) / 2];
  s.rms = std::sqrt(sum_squared / static_cast<double>(k));
  s.max = sorted[k - 1];
  return s;
}

common::JsonObject statsJson(const ThresholdStats& s) {
  common::JsonObject o;
  o.add("threshold", s.threshold)
      .add("kept", static_cast<double>(s.kept))
      .add("fraction", s.fraction)
      .add("mean", s.mean)
      .add("stddev", s.stddev)
      .add("median", s.median)
      .add("rms", s.rms)
      .add("max", s.max);
  return o;
}

common::JsonObject boxJson(const Eigen::AlignedBox3d& b) {
  common::JsonObject o;
  if (b.isEmpty()) return o;
  o.add("min", std::vector<double>{b.min().x(), b.min().y(), b.min().z()})
      .add("max", std::vector<double>{b.max().x(), b.max().y(), b.max().z()});
  return o;
}

}  // namespace

Eigen::AlignedBox3d boundingBox(const std::vector<Eigen::Vector3f>& points) {
  Eigen::AlignedBox3d box;
  for (const auto& p : points) {
    if (p.allFinite()) box.extend(p.cast<double>());
  }
  return box;
}

Eigen::AlignedBox3d sharedRegion(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b,
                                 double margin) {
  if (a.isEmpty() || b.isEmpty()) return Eigen::AlignedBox3d();
  return grown(a, margin).intersection(grown(b, margin));
}

common::PointCloud cropCloud(const common::PointCloud& cloud, const Eigen::AlignedBox3d& box) {
  std::vector<size_t> keep;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (p.allFinite() && box.contains(p.cast<double>())) keep.push_back(i);
  }
  return cloud.select(keep);
}

common::TriangleMesh cropMesh(const common::TriangleMesh& mesh, const Eigen::AlignedBox3d& box) {
  common::TriangleMesh out;
  std::vector<int> remap(mesh.vertices.size(), -1);
  std::vector<size_t> used;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    Eigen::AlignedBox3d tb;
    for (int k = 0; k < 3; ++k) tb.extend(mesh.vertices.points[t[k]].cast<double>());
    if (!box.intersects(tb)) continue;
    Eigen::Vector3i nt;
    for (int k = 0; k < 3; ++k) {
      int& r = remap[t[k]];
      if (r < 0) {
        r = static_cast<int>(used.size());
        used.push_back(static_cast<size_t>(t[k]));
      }
      nt[k] = r;
    }
    out.triangles.push_back(nt);
  }
  out.vertices = mesh.vertices.select(used);
  return out;
}

common::PointCloud transformCloud(const common::PointCloud& cloud,
                                  const Eigen::Isometry3d& transform) {
  common::PointCloud out = cloud;
  for (auto& p : out.points) p = (transform * p.cast<double>()).cast<float>();
  const Eigen::Matrix3d r = transform.linear();
  for (auto& n : out.normals) n = (r * n.cast<double>()).cast<float>();
  return out;
}

DistanceStats computeStatistics(const std::vector<double>& distances,
                                const std::vector<double>& thresholds, int bins,
                                double histogram_max) {
  if (bins < 1) throw std::invalid_argument("statistics: the histogram needs at least one bin");
  for (double t : thresholds) {
    if (!(t > 0.0) || !std::isfinite(t)) {
      throw std::invalid_argument("statistics: every threshold must be a positive number");
    }
  }
  DistanceStats s;
  s.points = distances.size();
  std::vector<double> sorted;
  sorted.reserve(distances.size());
  for (double d : distances) {
    if (std::isfinite(d)) sorted.push_back(d);
  }
  std::sort(sorted.begin(), sorted.end());
  s.measured = sorted.size();
  s.all = statsOfPrefix(sorted, sorted.size(), kInf);
  std::vector<double> ts = thresholds;
  std::sort(ts.begin(), ts.end());
  for (double t : ts) {
    const size_t k =
        static_cast<size_t>(std::upper_bound(sorted.begin(), sorted.end(), t) - sorted.begin());
    s.thresholds.push_back(statsOfPrefix(sorted, k, t));
  }
  double top = histogram_max;
  if (!(top > 0.0)) {
    // The 99th percentile keeps the bins on the bulk of the distances.
    top = sorted.empty() ? 0.0 : sorted[static_cast<size_t>(0.99 * (sorted.size() - 1))];
    if (!ts.empty()) top = std::min(top, ts.back());
  }
  if (!(top > 0.0)) top = 1e-3;
  Histogram& h = s.histogram;
  h.min = 0.0;
  h.max = top;
  h.counts.assign(static_cast<size_t>(bins), 0);
  for (double d : sorted) {
    if (d > top) {
      ++h.overflow;
      continue;
    }
    const size_t b = std::min(static_cast<size_t>(d / top * bins), static_cast<size_t>(bins - 1));
    ++h.counts[b];
  }
  return s;
}

std::string formatTable(const DistanceStats& stats) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-13s | %-20s | %-22s | %12s | %8s | %10s | %10s\n",
                "Threshold (m)", "Average Distance (m)", "Standard Deviation (m)", "Points Kept",
                "Kept (%)", "Median (m)", "RMS (m)");
  out += line;
  out += std::string(13, '-') + "-|-" + std::string(20, '-') + "-|-" + std::string(22, '-') +
         "-|-" + std::string(12, '-') + "-|-" + std::string(8, '-') + "-|-" + std::string(10, '-') +
         "-|-" + std::string(10, '-') + "\n";
  auto row = [&](const ThresholdStats& s, const std::string& label) {
    std::snprintf(line, sizeof(line), "%-13s | %20.4f | %22.4f | %12zu | %8.2f | %10.4f | %10.4f\n",
                  label.c_str(), s.mean, s.stddev, s.kept, 100.0 * s.fraction, s.median, s.rms);
    out += line;
  };
  for (const ThresholdStats& s : stats.thresholds) {
    char label[32];
    std::snprintf(label, sizeof(label), "%g", s.threshold);
    row(s, label);
  }
  row(stats.all, "all");
  std::snprintf(line, sizeof(line),
                "(%zu of %zu points measured; standard deviation over the points kept, "
                "population)\n",
                stats.measured, stats.points);
  out += line;
  return out;
}

std::string formatHistogram(const Histogram& h, int width) {
  std::string out;
  size_t peak = h.overflow;
  for (size_t c : h.counts) peak = std::max(peak, c);
  char line[256];
  auto bar = [&](size_t c) {
    const int n = peak ? static_cast<int>(std::lround(static_cast<double>(c) * width / peak)) : 0;
    return std::string(static_cast<size_t>(std::max(n, c > 0 ? 1 : 0)), '#');
  };
  const double w = h.binWidth();
  // Enough decimals to tell the bin edges apart (at least millimetres).
  const int decimals =
      w > 0.0 ? std::clamp(static_cast<int>(std::ceil(-std::log10(w))) + 1, 3, 9) : 3;
  const int field = decimals + 5;
  for (size_t i = 0; i < h.counts.size(); ++i) {
    std::snprintf(line, sizeof(line), "%*.*f - %*.*f m | %10zu | ", field, decimals, h.min + w * i,
                  field, decimals, h.min + w * (i + 1), h.counts[i]);
    out += line + bar(h.counts[i]) + "\n";
  }
  std::snprintf(line, sizeof(line), "%*s > %*.*f m | %10zu | ", field, "", field, decimals, h.max,
                h.overflow);
  out += line + bar(h.overflow) + "\n";
  return out;
}

Eigen::AlignedBox3d parseBox(const std::string& text) {
  const std::vector<double> v = parseNumbers(text, "--crop");
  if (v.size() != 6) {
    throw std::invalid_argument("--crop: expected 6 numbers xmin,ymin,zmin,xmax,ymax,zmax, got " +
                                std::to_string(v.size()));
  }
  const Eigen::Vector3d lo(v[0], v[1], v[2]), hi(v[3], v[4], v[5]);
  if (!(lo.array() < hi.array()).all()) {
    throw std::invalid_argument("--crop: each minimum must be below its maximum");
  }
  return Eigen::AlignedBox3d(lo, hi);
}

std::vector<double> parseThresholds(const std::string& text) {
  std::vector<double> v = parseNumbers(text, "--thresholds");
  for (double t : v) {
    if (!(t > 0.0)) throw std::invalid_argument("--thresholds: every threshold must be positive");
  }
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

Eigen::Vector3d parseVector3(const std::string& text, const std::string& what) {
  const std::vector<double> v = parseNumbers(text, what);
  if (v.size() != 3) {
    throw std::invalid_argument(what + ": expected 3 numbers, got " + std::to_string(v.size()));
  }
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

Eigen::Isometry3d parseTransform(const std::string& text) {
  const std::vector<double> v = parseNumbers(text, "--initial-transform");
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (v.size() == 6) {
    const double deg = M_PI / 180.0;
    t.linear() = fromRollPitchYaw(v[3] * deg, v[4] * deg, v[5] * deg);
    t.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    return t;
  }
  if (v.size() == 16) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = v[static_cast<size_t>(i)];
    const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
    if ((r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-4 ||
        std::abs(r.determinant() - 1.0) > 1e-4 || m.row(3).head<3>().norm() > 1e-9 ||
        std::abs(m(3, 3) - 1.0) > 1e-9) {
      throw std::invalid_argument("--initial-transform: the 4x4 matrix is not a rigid transform");
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
    t.linear() = svd.matrixU() * svd.matrixV().transpose();
    t.translation() = m.topRightCorner<3, 1>();
    return t;
  }
  throw std::invalid_argument(
      "--initial-transform: expected x,y,z,roll,pitch,yaw (m, degrees) or 16 numbers of a 4x4 "
      "matrix, got " +
      std::to_string(v.size()) + " numbers");
}

void validateConfig(const CompareConfig& c) {
  if (c.crop && (c.crop->isEmpty() || !c.crop->min().allFinite() || !c.crop->max().allFinite())) {
    throw std::invalid_argument("comparison: the crop box is empty or not finite");
  }
  if (!(c.region_margin >= 0.0) || !std::isfinite(c.region_margin)) {
    throw std::invalid_argument("comparison: the region margin must be >= 0");
  }
  if (!(c.max_distance > 0.0)) {
    throw std::invalid_argument("comparison: the maximum distance must be positive");
  }
  if (c.histogram_bins < 1) {
    throw std::invalid_argument("comparison: the histogram needs at least one bin");
  }
  for (double t : c.thresholds) {
    if (!(t > 0.0) || !std::isfinite(t)) {
      throw std::invalid_argument("comparison: every threshold must be a positive number");
    }
  }
  if (c.align) validateConfig(c.alignment);
}

std::vector<double> measureDistances(const ClosestPointQuery& query,
                                     const std::vector<Eigen::Vector3f>& points,
                                     double max_distance, int threads,
                                     const std::function<void(size_t, size_t)>& progress) {
  std::vector<double> out(points.size(), kInf);
  unsigned n_threads = threads > 0 ? static_cast<unsigned>(threads)
                                   : std::max(1u, std::thread::hardware_concurrency());
  n_threads =
      static_cast<unsigned>(std::min<size_t>(n_threads, std::max<size_t>(1, points.size() / 1024)));
  // Neighbouring points of a scan or a sampled surface are close: the previous
  // point's distance plus the step between them bounds the next distance, which
  // keeps the BVH search small. The result stays exact: the closest point lies
  // within the bound, and a miss (rounding) falls back to the full search.
  auto work = [&](size_t begin, size_t end) {
    Eigen::Vector3d previous = Eigen::Vector3d::Zero();
    double previous_distance = kInf;
    for (size_t i = begin; i < end; ++i) {
      if (!points[i].allFinite()) continue;
      const Eigen::Vector3d p = points[i].cast<double>();
      double bound = previous_distance + (p - previous).norm();
      bound = bound * (1.0 + 1e-6) + 1e-6;
      ClosestPoint cp;
      if (bound < max_distance) cp = query.closest(p, bound);
      if (!cp.found()) cp = query.closest(p, max_distance);
      out[i] = cp.distance;
      if (cp.found()) {
        previous = p;
        previous_distance = cp.distance;
      }
    }
  };
  constexpr size_t kBlock = 4096;
  const size_t chunk = std::max<size_t>(size_t(1) << 18, points.size() / 50);
  for (size_t chunk_begin = 0; chunk_begin < points.size(); chunk_begin += chunk) {
    const size_t chunk_end = std::min(points.size(), chunk_begin + chunk);
    std::atomic<size_t> next{chunk_begin};
    auto worker = [&]() {
      for (size_t b; (b = next.fetch_add(kBlock)) < chunk_end;)
        work(b, std::min(chunk_end, b + kBlock));
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    if (progress) progress(chunk_end, points.size());
  }
  return out;
}

CompareResult compareModels(const common::TriangleMesh& model, const common::PointCloud& reference,
                            const CompareConfig& config, const CompareProgress& progress) {
  validateConfig(config);
  if (model.triangles.empty()) throw std::invalid_argument("the model mesh has no triangles");
  model.validate();
  CompareResult result;
  result.model_triangles = model.triangles.size();
  const common::PointCloud valid = reference.validOnly();
  result.reference_points = valid.size();
  if (valid.empty()) throw std::invalid_argument("the reference has no valid points");

  // Distances up to this are exact after cropping the mesh (see cropMesh).
  double mesh_margin = config.region_margin;
  for (double t : config.thresholds) mesh_margin = std::max(mesh_margin, t);

  common::TriangleMesh cropped;
  const common::TriangleMesh* part = &model;
  if (config.crop) {
    cropped = cropMesh(model, grown(*config.crop, mesh_margin));
    if (cropped.triangles.empty()) {
      throw std::invalid_argument("no triangle of the model lies in the crop box");
    }
    part = &cropped;
  }
  auto query = std::make_unique<ClosestPointQuery>(*part);

  common::Stopwatch watch;
  result.model_T_reference = config.initial;
  if (config.align) {
    mesh::AlignConfig ac = config.alignment;
    if (ac.threads == 0) ac.threads = config.threads;
    // Cleaning before the fit: the points near the (cropped) model, unless the
    // start is so far off that few are (the coarse step then needs them all).
    const Eigen::AlignedBox3d model_box = boundingBox(part->vertices.points);
    const Eigen::AlignedBox3d near = grown(model_box, 0.1 * model_box.diagonal().norm());
    std::vector<Eigen::Vector3f> nearby;
    for (const auto& p : valid.points) {
      if (near.contains(config.initial * p.cast<double>())) nearby.push_back(p);
    }
    const bool use_nearby = nearby.size() >= 10 && nearby.size() >= valid.size() / 10;
    result.alignment =
        alignToMesh(use_nearby ? nearby : valid.points, *part, *query, config.initial, ac,
                    progress ? [&](size_t done, size_t total) { progress("align", done, total); }
                             : std::function<void(size_t, size_t)>());
    result.model_T_reference = result.alignment.transform;
    result.aligned = true;
  }
  result.align_seconds = watch.seconds();

  watch.restart();
  const common::PointCloud moved = transformCloud(valid, result.model_T_reference);
  result.region = sharedRegion(boundingBox(part->vertices.points), boundingBox(moved.points),
                               config.region_margin);
  if (config.crop) result.region = result.region.intersection(*config.crop);
  if (result.region.isEmpty()) {
    throw std::invalid_argument("the model and the reference do not overlap" +
                                std::string(config.crop ? " inside the crop box" : ""));
  }
  result.reference = cropCloud(moved, result.region);
  if (result.reference.empty()) {
    throw std::invalid_argument("no reference point lies in the region shared with the model");
  }
  common::TriangleMesh shared = cropMesh(*part, grown(result.region, mesh_margin));
  if (shared.triangles.size() < part->triangles.size()) {
    if (shared.triangles.empty()) {
      throw std::invalid_argument("no triangle of the model lies in the shared region");
    }
    query = std::make_unique<ClosestPointQuery>(shared);
  }
  result.compared_triangles = query->triangleCount();
  result.distances = measureDistances(
      *query, result.reference.points, config.max_distance, config.threads,
      progress ? [&](size_t done, size_t total) { progress("distances", done, total); }
               : std::function<void(size_t, size_t)>());
  result.stats = computeStatistics(result.distances, config.thresholds, config.histogram_bins,
                                   config.histogram_max);
  result.distance_seconds = watch.seconds();
  return result;
}

std::string formatTransform(const Eigen::Isometry3d& t) {
  std::string out;
  char line[256];
  const Eigen::Matrix4d m = t.matrix();
  for (int r = 0; r < 4; ++r) {
    std::snprintf(line, sizeof(line), "  [ %12.6f %12.6f %12.6f %16.6f ]\n", m(r, 0), m(r, 1),
                  m(r, 2), m(r, 3));
    out += line;
  }
  const Eigen::Vector3d rpy = rollPitchYaw(t.linear()) * (180.0 / M_PI);
  std::snprintf(line, sizeof(line),
                "  translation (m): %.6f %.6f %.6f\n  roll pitch yaw (deg): %.4f %.4f %.4f\n",
                t.translation().x(), t.translation().y(), t.translation().z(), rpy.x(), rpy.y(),
                rpy.z());
  out += line;
  return out;
}

std::string formatAlignment(const CompareResult& r) {
  if (!r.aligned) return "alignment: skipped\n";
  const AlignResult& a = r.alignment;
  char line[320];
  std::snprintf(line, sizeof(line),
                "alignment: %s after %d iterations, RMS %.4f m, inliers %.1f%% of %zu points, "
                "coarse step %s (%.1f%% of the points near the mesh at the start), %.2f s\n",
                a.converged ? "converged" : "not converged", a.iterations, a.rms,
                100.0 * a.inlier_fraction, a.points_used, a.coarse_used ? "used" : "not needed",
                100.0 * a.initial_fraction, r.align_seconds);
  return line;
}

common::JsonObject toJson(const Eigen::Isometry3d& t) {
  std::vector<double> m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m.push_back(t.matrix()(r, c));
  }
  const Eigen::Vector3d rpy = rollPitchYaw(t.linear()) * (180.0 / M_PI);
  common::JsonObject o;
  o.add("matrix", m)
      .add("translation",
           std::vector<double>{t.translation().x(), t.translation().y(), t.translation().z()})
      .add("roll_pitch_yaw_deg", std::vector<double>{rpy.x(), rpy.y(), rpy.z()});
  return o;
}

common::JsonObject toJson(const DistanceStats& s) {
  std::vector<common::JsonObject> rows;
  for (const ThresholdStats& t : s.thresholds) rows.push_back(statsJson(t));
  std::vector<double> counts(s.histogram.counts.begin(), s.histogram.counts.end());
  common::JsonObject h;
  h.add("min", s.histogram.min)
      .add("max", s.histogram.max)
      .add("bin_width", s.histogram.binWidth())
      .add("counts", counts)
      .add("overflow", static_cast<double>(s.histogram.overflow));
  common::JsonObject o;
  o.add("points", static_cast<double>(s.points))
      .add("measured", static_cast<double>(s.measured))
      .add("stddev_kind", "population")
      .add("all", statsJson(s.all))
      .add("thresholds", rows)
      .add("histogram", h);
  return o;
}

common::JsonObject toJson(const CompareResult& r) {
  common::JsonObject a;
  a.add("aligned", r.aligned);
  if (r.aligned) {
    a.add("converged", r.alignment.converged)
        .add("iterations", r.alignment.iterations)
        .add("rms", r.alignment.rms)
        .add("inlier_fraction", r.alignment.inlier_fraction)
        .add("points_used", static_cast<double>(r.alignment.points_used))
        .add("coarse_used", r.alignment.coarse_used)
        .add("initial_fraction", r.alignment.initial_fraction)
        .add("transform", toJson(r.alignment.transform));
  }
  common::JsonObject o;
  o.add("model_T_reference", toJson(r.model_T_reference))
      .add("alignment", a)
      .add("region", boxJson(r.region))
      .add("reference_points", static_cast<double>(r.reference_points))
      .add("compared_points", static_cast<double>(r.reference.size()))
      .add("model_triangles", static_cast<double>(r.model_triangles))
      .add("compared_triangles", static_cast<double>(r.compared_triangles))
      .add("statistics", toJson(r.stats))
      .add("align_seconds", r.align_seconds)
      .add("distance_seconds", r.distance_seconds);
  return o;
}

common::PointCloud withDistances(const common::PointCloud& cloud,
                                 const std::vector<double>& distances) {
  if (distances.size() != cloud.size()) {
    throw std::invalid_argument("withDistances: " + std::to_string(distances.size()) +
                                " distances for " + std::to_string(cloud.size()) + " points");
  }
  common::PointCloud out = cloud;
  common::ScalarField& f = out.addScalar("distance");
  f.values.resize(distances.size());
  for (size_t i = 0; i < distances.size(); ++i) {
    f.values[i] = std::isfinite(distances[i]) ? static_cast<float>(distances[i])
                                              : std::numeric_limits<float>::quiet_NaN();
  }
  return out;
}

}  // namespace mesh
}  // namespace hull_modelling
