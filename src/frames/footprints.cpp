#include "hull_modelling/frames/footprints.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/json.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/mesh/ray_query.h"

namespace hull_modelling {
namespace frames {

std::string FootprintConfig::check() const {
  if (select_every < 1) return "select_every must be at least 1";
  if (!(report_window >= 0)) return "report_window must be >= 0";
  if (!(stamp_tolerance >= 0)) return "stamp_tolerance must be >= 0";
  if (!(max_range > 0)) return "max_range must be positive";
  if (!(lidar_axis_angle > 0 && lidar_axis_angle < M_PI / 2))
    return "lidar_axis_angle must be in (0, pi/2)";
  if (lidar_min_points < 1) return "lidar_min_points must be at least 1";
  if (!(lidar_inlier_distance > 0)) return "lidar_inlier_distance must be positive";
  if (!(lidar_inlier_distance_per_m >= 0)) return "lidar_inlier_distance_per_m must be >= 0";
  return "";
}

const char* hitSourceName(HitSource s) {
  switch (s) {
    case HitSource::kMesh:
      return "mesh";
    case HitSource::kLidar:
      return "lidar";
    case HitSource::kNone:
      break;
  }
  return "none";
}

const char* cornerSourceName(CornerSource s) {
  switch (s) {
    case CornerSource::kMesh:
      return "mesh";
    case CornerSource::kPlane:
      return "plane";
    case CornerSource::kNone:
      break;
  }
  return "none";
}

const char* failureName(FootprintFailure f) {
  switch (f) {
    case FootprintFailure::kNone:
      return "none";
    case FootprintFailure::kBadPose:
      return "bad_pose";
    case FootprintFailure::kBadCamera:
      return "bad_camera";
    case FootprintFailure::kNoDepthSource:
      return "no_depth_source";
    case FootprintFailure::kMeshMissed:
      return "mesh_missed";
    case FootprintFailure::kNoLidarPoints:
      return "no_lidar_points";
  }
  return "unknown";
}

std::array<Eigen::Vector3d, 5> centreAndCornerRays(const CameraModel& camera) {
  const double w = camera.width, h = camera.height;
  const std::vector<Eigen::Vector2d> raw = {{0.5 * (w - 1), 0.5 * (h - 1)},
                                            {-0.5, -0.5},
                                            {w - 0.5, -0.5},
                                            {w - 0.5, h - 0.5},
                                            {-0.5, h - 0.5}};
  const std::vector<Eigen::Vector2d> px = camera.undistort(raw);
  std::array<Eigen::Vector3d, 5> rays;
  for (size_t i = 0; i < 5; ++i) {
    rays[i] = Eigen::Vector3d((px[i].x() - camera.cx) / camera.fx,
                              (px[i].y() - camera.cy) / camera.fy, 1.0)
                  .normalized();
  }
  return rays;
}

namespace {

/// Depth and normal along the axis from the LiDAR points near it.
struct LidarDepth {
  bool ok = false;
  bool plane = false;  ///< the depth is the axis' hit on a fitted plane (else the median)
  size_t points = 0;
  double depth = 0.0;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< zero when no plane fits
};

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< unit; zero when none
  double offset = 0.0;                               ///< normal . p = offset on the plane
  double distance(const Eigen::Vector3d& p) const { return std::abs(normal.dot(p) - offset); }
};

/// The least-squares plane of the points where `use` is set, or none when
/// there are fewer than 3 or they spread in one direction only (a scan line).
Plane fitPlane(const std::vector<Eigen::Vector3d>& p, const std::vector<char>& use) {
  Plane out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    if (!use[i]) continue;
    mean += p[i];
    ++n;
  }
  if (n < 3) return out;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < p.size(); ++i) {
    if (use[i]) cov += (p[i] - mean) * (p[i] - mean).transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov / static_cast<double>(n));
  const Eigen::Vector3d lambda = eig.eigenvalues();  // increasing
  if (!(lambda[1] > 1e-6 && lambda[1] > 4.0 * lambda[0])) return out;
  out.normal = eig.eigenvectors().col(0);
  out.offset = out.normal.dot(mean);
  return out;
}

/// The surface the axis meets, from the LiDAR points in the cone round it: a
/// plane fitted robustly to all of them (MSAC over sampled triples, each
/// point's support weighted by its nearness to the axis, so that where the
/// cone straddles an edge the surface under the axis wins), then refitted to
/// its inliers, which lie within lidar_inlier_distance (+ per metre of range)
/// of it. The axis meets that plane; the median depth is kept only when no
/// plane fits (too few points, a single scan line, the plane seen edge-on).
LidarDepth lidarDepth(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                      const std::vector<Eigen::Vector3f>& points, const FootprintConfig& config) {
  LidarDepth out;
  const double tan_max = std::tan(config.lidar_axis_angle);
  std::vector<Eigen::Vector3d> near;  // points in the cone
  std::vector<double> depths;         // along the axis
  std::vector<double> laterals;       // off the axis, in cone radii
  for (const Eigen::Vector3f& pf : points) {
    if (!pf.allFinite()) continue;
    const Eigen::Vector3d v = pf.cast<double>() - o;
    const double depth = v.dot(d);
    if (!(depth > 0) || depth > config.max_range) continue;
    const double lateral = (v - depth * d).norm() / (tan_max * depth);
    if (lateral > 1.0) continue;
    near.push_back(pf.cast<double>());
    depths.push_back(depth);
    laterals.push_back(lateral);
  }
  out.points = near.size();
  if (near.size() < config.lidar_min_points) return out;
  std::vector<double> sorted = depths;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  out.ok = true;
  out.depth = median;
  if (near.size() < 3) return out;

  const double inlier = config.lidar_inlier_distance + config.lidar_inlier_distance_per_m * median;
  // Support near the axis counts most: a Gaussian of 0.35 cone radii.
  const size_t n = near.size();
  std::vector<double> weights(n);
  for (size_t i = 0; i < n; ++i) {
    weights[i] = std::exp(-0.5 * laterals[i] * laterals[i] / (0.35 * 0.35));
  }
  // The surface under the axis holds (2 of) the 3 points nearest the axis,
  // however many more a surface beside or beyond it has.
  std::vector<size_t> axial(n);
  for (size_t i = 0; i < n; ++i) axial[i] = i;
  const size_t n_axial = std::min<size_t>(3, n);
  std::partial_sort(axial.begin(), axial.begin() + n_axial, axial.end(),
                    [&](size_t a, size_t b) { return laterals[a] < laterals[b]; });
  axial.resize(n_axial);
  const size_t axial_needed = std::min<size_t>(2, n_axial);
  auto cost = [&](const Plane& plane) {
    double c = 0.0;
    for (size_t i = 0; i < near.size(); ++i) {
      const double e = std::min(plane.distance(near[i]), inlier) / inlier;
      c += weights[i] * e * e;
    }
    return c;
  };
  // Sampled triples, each with one of the points nearest the axis (a fixed
  // seed: the same footprint every time), or all of them when there are few.
  Plane best;
  double best_cost = std::numeric_limits<double>::infinity();
  auto consider = [&](size_t a, size_t b, size_t c) {
    Eigen::Vector3d normal = (near[b] - near[a]).cross(near[c] - near[a]);
    const double len = normal.norm();
    if (!(len > 1e-9)) return;
    Plane plane;
    plane.normal = normal / len;
    plane.offset = plane.normal.dot(near[a]);
    size_t on_axis = 0;
    for (size_t i : axial) on_axis += plane.distance(near[i]) <= inlier;
    if (on_axis < axial_needed) return;
    const double c_cost = cost(plane);
    if (c_cost < best_cost) {
      best_cost = c_cost;
      best = plane;
    }
  };
  constexpr size_t kTriples = 400;
  if (n * (n - 1) * (n - 2) / 6 <= kTriples) {
    for (size_t a = 0; a < n; ++a)
      for (size_t b = a + 1; b < n; ++b)
        for (size_t c = b + 1; c < n; ++c) consider(a, b, c);
  } else {
    uint64_t state = 0x9e3779b97f4a7c15ull;
    auto next = [&]() {  // splitmix64
      uint64_t z = (state += 0x9e3779b97f4a7c15ull);
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
      return static_cast<size_t>((z ^ (z >> 31)) % n);
    };
    for (size_t k = 0; k < kTriples; ++k) {
      // Each triple holds one of the points nearest the axis.
      const size_t a = axial[k % n_axial], b = next(), c = next();
      if (a != b && b != c && a != c) consider(a, b, c);
    }
  }
  if (best.normal.squaredNorm() == 0) return out;
  // Without a plane after all, the median depth of that surface's points.
  std::vector<double> on_best;
  for (size_t i = 0; i < n; ++i) {
    if (best.distance(near[i]) <= inlier) on_best.push_back(depths[i]);
  }
  std::nth_element(on_best.begin(), on_best.begin() + on_best.size() / 2, on_best.end());
  out.depth = on_best[on_best.size() / 2];
  // Refit to the inliers until they no longer change.
  Plane plane = best;
  std::vector<char> use(n, 0);
  for (int iteration = 0; iteration < 5; ++iteration) {
    std::vector<char> next_use(n, 0);
    for (size_t i = 0; i < n; ++i) next_use[i] = plane.distance(near[i]) <= inlier;
    if (iteration > 0 && next_use == use) break;
    use.swap(next_use);
    const Plane refit = fitPlane(near, use);
    if (refit.normal.squaredNorm() == 0) return out;  // the inliers are a scan line
    plane = refit;
  }
  Eigen::Vector3d normal = plane.normal;
  if (normal.dot(d) > 0) normal = -normal;
  const double denom = d.dot(normal);
  if (std::abs(denom) < 0.1) return out;  // the plane is seen edge-on: keep the median
  const double t = (plane.offset - plane.normal.dot(o)) / plane.normal.dot(d);
  if (!(t > 0) || t > config.max_range) return out;
  out.depth = t;
  out.normal = normal;
  out.plane = true;
  return out;
}

}  // namespace

FootprintResult computeFootprint(const FootprintImage& image, const FootprintConfig& config,
                                 const mesh::RayQuery* mesh,
                                 const std::vector<Eigen::Vector3f>* lidar_hull) {
  FootprintResult result;
  Footprint& f = result.footprint;
  f.stamp = image.stamp;
  f.image_file = image.image_file;
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  f.outline.fill(nan);
  f.corner_source.fill(CornerSource::kNone);
  if (!std::isfinite(image.stamp) || !common::isRigid(image.hull_T_camera)) {
    result.failure = FootprintFailure::kBadPose;
    return result;
  }
  if (!image.camera.valid()) {
    result.failure = FootprintFailure::kBadCamera;
    return result;
  }
  if (mesh == nullptr && lidar_hull == nullptr) {
    result.failure = FootprintFailure::kNoDepthSource;
    return result;
  }
  const Eigen::Vector3d o = image.hull_T_camera.translation();
  const Eigen::Matrix3d r = image.hull_T_camera.linear();
  f.camera_position = o;
  f.camera_orientation = Eigen::Quaterniond(r).normalized();
  const std::array<Eigen::Vector3d, 5> rays = centreAndCornerRays(image.camera);
  const Eigen::Vector3d d = r * rays[0];
  if (mesh != nullptr) {
    const mesh::MeshHit hit = mesh->intersect(o, d, 0.0, config.max_range);
    if (!hit.found()) {
      result.failure = FootprintFailure::kMeshMissed;
      return result;
    }
    f.source = HitSource::kMesh;
    f.distance = hit.distance;
    f.hit = hit.point;
    f.normal = hit.normal;
  } else {
    const LidarDepth depth = lidarDepth(o, d, *lidar_hull, config);
    f.lidar_points = depth.points;
    f.lidar_plane = depth.plane;
    if (!depth.ok) {
      result.failure = FootprintFailure::kNoLidarPoints;
      return result;
    }
    f.source = HitSource::kLidar;
    f.distance = depth.depth;
    f.hit = o + depth.depth * d;
    // Without a plane, the surface is taken square to the axis.
    f.normal = depth.normal.squaredNorm() > 0 ? depth.normal : Eigen::Vector3d(-d);
  }
  f.incidence = std::acos(std::clamp(-d.dot(f.normal), -1.0, 1.0));
  f.resolution =
      1000.0 * f.distance /
      (std::min(image.camera.fx, image.camera.fy) * std::max(1e-6, std::cos(f.incidence)));
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d rk = r * rays[k + 1];
    if (mesh != nullptr) {
      const mesh::MeshHit hit = mesh->intersect(o, rk, 0.0, config.max_range);
      if (hit.found()) {
        f.outline[k] = hit.point;
        f.corner_source[k] = CornerSource::kMesh;
        continue;
      }
    }
    // The plane through the centre hit, with the hull's normal there.
    const double denom = rk.dot(f.normal);
    if (denom < -1e-9) {
      const double t = (f.hit - o).dot(f.normal) / denom;
      if (t > 0 && t <= config.max_range) {
        f.outline[k] = o + t * rk;
        f.corner_source[k] = CornerSource::kPlane;
      }
    }
  }
  return result;
}

// ---------------------------------------------------------------------------
// ImageSelector

ImageSelector::ImageSelector(const FootprintConfig& config) : config_(config) {
  const std::string problem = config.check();
  if (!problem.empty()) throw std::invalid_argument("footprints: " + problem);
}

void ImageSelector::expire(double now) {
  const double oldest = now - config_.report_window;
  while (!held_.empty() && held_.front() < oldest - config_.stamp_tolerance) held_.pop_front();
  while (!waiting_.empty() && waiting_.front().report.stamp < oldest - config_.stamp_tolerance) {
    ++counters_.reports_unmatched;
    waiting_.pop_front();
  }
}

void ImageSelector::remember(const DefectReport& report, double stamp) {
  for (auto& [s, list] : reports_) {
    if (s == stamp) {
      list.push_back(report);
      return;
    }
  }
  reports_.emplace_back(stamp, std::vector<DefectReport>{report});
}

const std::vector<DefectReport>* ImageSelector::reportsFor(double stamp) const {
  for (const auto& [s, list] : reports_) {
    if (s == stamp) return &list;
  }
  return nullptr;
}

ImageSelector::ImageDecision ImageSelector::addImage(double stamp) {
  if (stamp < newest_ - config_.stamp_tolerance) {
    // Time went backwards (a new bag, a restarted clock): start over.
    ++counters_.restarts;
    counters_.reports_unmatched += waiting_.size();
    held_.clear();
    waiting_.clear();
    selected_.clear();
    reports_.clear();
    index_ = 0;
  }
  newest_ = stamp;
  expire(stamp);
  ++counters_.images;
  const uint64_t index = index_++;
  bool named = false;
  for (auto it = waiting_.begin(); it != waiting_.end();) {
    if (std::abs(it->report.stamp - stamp) <= config_.stamp_tolerance) {
      remember(it->report, stamp);
      named = true;
      it = waiting_.erase(it);
    } else {
      ++it;
    }
  }
  if (index % config_.select_every == 0) {
    ++counters_.selected;
    selected_.push_back(stamp);
    return ImageDecision::kSelected;
  }
  if (named) {
    ++counters_.selected_by_report;
    selected_.push_back(stamp);
    return ImageDecision::kSelectedByReport;
  }
  held_.push_back(stamp);
  return ImageDecision::kHeld;
}

ImageSelector::ReportDecision ImageSelector::addReport(const DefectReport& report,
                                                       double* stamp_of_image) {
  if (!std::isfinite(report.stamp) || !std::isfinite(report.score)) {
    ++counters_.reports_invalid;
    return ReportDecision::kInvalid;
  }
  ++counters_.reports;
  const double tol = config_.stamp_tolerance;
  // Kept images, newest first (reports usually name recent ones).
  for (auto it = selected_.rbegin(); it != selected_.rend(); ++it) {
    if (std::abs(*it - report.stamp) <= tol) {
      remember(report, *it);
      if (stamp_of_image) *stamp_of_image = *it;
      return ReportDecision::kMarkedSelected;
    }
    if (*it < report.stamp - tol) break;
  }
  for (auto it = held_.begin(); it != held_.end(); ++it) {
    if (std::abs(*it - report.stamp) <= tol) {
      const double stamp = *it;
      held_.erase(it);
      selected_.insert(std::upper_bound(selected_.begin(), selected_.end(), stamp), stamp);
      remember(report, stamp);
      ++counters_.selected_by_report;
      if (stamp_of_image) *stamp_of_image = stamp;
      return ReportDecision::kSelectedHeld;
    }
  }
  if (report.stamp < newest_ - config_.report_window - tol) {
    ++counters_.reports_too_late;
    return ReportDecision::kTooLate;
  }
  waiting_.push_back({report, newest_});
  return ReportDecision::kWaiting;
}

// ---------------------------------------------------------------------------
// FootprintPipeline

FootprintPipeline::FootprintPipeline(const FootprintConfig& config)
    : config_(config), selector_(config) {}

FootprintPipeline::~FootprintPipeline() = default;

void FootprintPipeline::countFailure(FootprintFailure f) {
  switch (f) {
    case FootprintFailure::kBadPose:
      ++counters_.skipped_bad_pose;
      break;
    case FootprintFailure::kBadCamera:
      ++counters_.skipped_bad_camera;
      break;
    case FootprintFailure::kNoDepthSource:
      ++counters_.skipped_no_depth;
      break;
    case FootprintFailure::kMeshMissed:
      ++counters_.skipped_mesh_missed;
      break;
    case FootprintFailure::kNoLidarPoints:
      ++counters_.skipped_no_lidar_points;
      break;
    case FootprintFailure::kNone:
      break;
  }
}

void FootprintPipeline::markDefects(Footprint* f) {
  const std::vector<DefectReport>* reports = selector_.reportsFor(f->stamp);
  if (reports == nullptr || reports->empty()) return;
  f->defect = true;
  const DefectReport* best = &reports->front();
  for (const DefectReport& r : *reports) {
    if (r.score > best->score) best = &r;
  }
  f->score = best->score;
  f->label = best->label;
}

Footprint* FootprintPipeline::keep(const Footprint& f, bool by_report) {
  auto at = std::upper_bound(footprints_.begin(), footprints_.end(), f.stamp,
                             [](double s, const Footprint& x) { return s < x.stamp; });
  at = footprints_.insert(at, f);
  at->selected_by_report = by_report;
  markDefects(&*at);
  ++counters_.footprints;
  if (at->source == HitSource::kMesh) ++counters_.with_mesh;
  if (at->source == HitSource::kLidar) ++counters_.with_lidar;
  for (CornerSource c : at->corner_source) counters_.corners_on_plane += c == CornerSource::kPlane;
  return &*at;
}

void FootprintPipeline::dropExpired() {
  const double oldest = newest_ - config_.report_window - config_.stamp_tolerance;
  while (!held_.empty() && held_.front().result.footprint.stamp < oldest) {
    ++counters_.skipped_not_kept;
    held_.pop_front();
  }
}

FootprintPipeline::Outcome FootprintPipeline::addImage(
    const FootprintImage& image, const std::vector<Eigen::Vector3f>* lidar_hull) {
  ++counters_.images;
  Outcome out;
  if (!std::isfinite(image.stamp)) {
    // No stamp to select it by or to name it in a report.
    ++counters_.skipped_bad_pose;
    out.failure = FootprintFailure::kBadPose;
    return out;
  }
  if (image.stamp < newest_ - config_.stamp_tolerance) held_.clear();  // a restart
  newest_ = image.stamp;
  const ImageSelector::ImageDecision decision = selector_.addImage(image.stamp);
  FootprintResult result = computeFootprint(image, config_, mesh_, lidar_hull);
  result.footprint.sequence = sequence_++;
  out.failure = result.failure;
  if (decision == ImageSelector::ImageDecision::kHeld) {
    held_.push_back({std::move(result)});
    dropExpired();
    return out;
  }
  dropExpired();
  if (!result.ok()) {
    countFailure(result.failure);
    return out;
  }
  out.kept = true;
  out.footprint =
      keep(result.footprint, decision == ImageSelector::ImageDecision::kSelectedByReport);
  return out;
}

FootprintPipeline::Outcome FootprintPipeline::addReport(const DefectReport& report) {
  Outcome out;
  double stamp = 0.0;
  const ImageSelector::ReportDecision d = selector_.addReport(report, &stamp);
  if (d == ImageSelector::ReportDecision::kMarkedSelected) {
    for (Footprint& f : footprints_) {
      if (f.stamp == stamp) {
        markDefects(&f);
        out.kept = true;
        out.footprint = &f;
        return out;
      }
    }
    return out;  // the kept image has no footprint
  }
  if (d == ImageSelector::ReportDecision::kSelectedHeld) {
    for (auto it = held_.begin(); it != held_.end(); ++it) {
      if (it->result.footprint.stamp != stamp) continue;
      const FootprintResult result = std::move(it->result);
      held_.erase(it);
      out.failure = result.failure;
      if (!result.ok()) {
        countFailure(result.failure);
        return out;
      }
      out.kept = true;
      out.footprint = keep(result.footprint, true);
      return out;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------
// Writers

namespace {

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string fixed(double v, int digits) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

const char* kCsvHeader =
    "sequence,stamp,image,source,camera_x,camera_y,camera_z,camera_qx,camera_qy,camera_qz,"
    "camera_qw,hit_x,hit_y,hit_z,normal_x,normal_y,normal_z,distance,incidence,resolution_mm_"
    "per_px,lidar_points,lidar_plane,defect,score,label,selected_by_report,"
    "corner0_x,corner0_y,corner0_z,corner0_source,corner1_x,corner1_y,corner1_z,corner1_source,"
    "corner2_x,corner2_y,corner2_z,corner2_source,corner3_x,corner3_y,corner3_z,corner3_source";

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        fields.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

HitSource parseHitSource(const std::string& s) {
  if (s == "mesh") return HitSource::kMesh;
  if (s == "lidar") return HitSource::kLidar;
  return HitSource::kNone;
}

CornerSource parseCornerSource(const std::string& s) {
  if (s == "mesh") return CornerSource::kMesh;
  if (s == "plane") return CornerSource::kPlane;
  return CornerSource::kNone;
}

std::vector<double> vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

void writeFootprintsCsv(const std::string& path, const std::vector<Footprint>& footprints) {
  common::writeFileAtomically(
      path,
      [&](std::ostream& out) {
        out << kCsvHeader << "\n";
        for (const Footprint& f : footprints) {
          const Eigen::Quaterniond& q = f.camera_orientation;
          out << f.sequence << ',' << fixed(f.stamp, 9) << ',' << csvField(f.image_file) << ','
              << hitSourceName(f.source);
          for (double v : {f.camera_position.x(), f.camera_position.y(), f.camera_position.z()})
            out << ',' << fixed(v, 6);
          for (double v : {q.x(), q.y(), q.z(), q.w()}) out << ',' << fixed(v, 9);
          for (double v : {f.hit.x(), f.hit.y(), f.hit.z()}) out << ',' << fixed(v, 6);
          for (double v : {f.normal.x(), f.normal.y(), f.normal.z()}) out << ',' << fixed(v, 9);
          out << ',' << fixed(f.distance, 6) << ',' << fixed(f.incidence, 9) << ','
              << fixed(f.resolution, 6) << ',' << f.lidar_points << ',' << (f.lidar_plane ? 1 : 0)
              << ',' << (f.defect ? 1 : 0) << ',' << fixed(f.score, 6) << ',' << csvField(f.label)
              << ',' << (f.selected_by_report ? 1 : 0);
          for (int k = 0; k < 4; ++k) {
            for (int i = 0; i < 3; ++i) out << ',' << fixed(f.outline[k][i], 6);
            out << ',' << cornerSourceName(f.corner_source[k]);
          }
          out << "\n";
        }
      },
      false);
}

std::vector<Footprint> readFootprintsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw common::IoError("cannot open " + path);
  std::string line;
  if (!std::getline(in, line) || line != kCsvHeader) {
    throw common::FormatError(path + ": not a footprints CSV (unexpected header)");
  }
  std::vector<Footprint> out;
  size_t row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    const std::vector<std::string> c = splitCsv(line);
    if (c.size() != 42) {
      throw common::FormatError(path + ":" + std::to_string(row) + ": " + std::to_string(c.size()) +
                                " fields, 42 expected");
    }
    auto num = [&](size_t i) {
      char* end = nullptr;
      const double v = std::strtod(c[i].c_str(), &end);
      if (end == c[i].c_str() || *end != '\0') {
        throw common::FormatError(path + ":" + std::to_string(row) + ": field " +
                                  std::to_string(i + 1) + " is not a number: '" + c[i] + "'");
      }
      return v;
    };
    Footprint f;
    f.sequence = static_cast<uint64_t>(num(0));
    f.stamp = num(1);
    f.image_file = c[2];
    f.source = parseHitSource(c[3]);
    f.camera_position = {num(4), num(5), num(6)};
    f.camera_orientation = Eigen::Quaterniond(num(10), num(7), num(8), num(9));
    f.hit = {num(11), num(12), num(13)};
    f.normal = {num(14), num(15), num(16)};
    f.distance = num(17);
    f.incidence = num(18);
    f.resolution = num(19);
    f.lidar_points = static_cast<size_t>(num(20));
    f.lidar_plane = num(21) != 0;
    f.defect = num(22) != 0;
    f.score = static_cast<float>(num(23));
    f.label = c[24];
    f.selected_by_report = num(25) != 0;
    for (int k = 0; k < 4; ++k) {
      f.outline[k] = {num(26 + 4 * k), num(27 + 4 * k), num(28 + 4 * k)};
      f.corner_source[k] = parseCornerSource(c[29 + 4 * k]);
    }
    out.push_back(f);
  }
  return out;
}

void writeFootprintsJson(const std::string& path, const std::vector<Footprint>& footprints,
                         const FootprintPipeline::Counters& counters, const std::string& frame) {
  std::vector<common::JsonObject> items;
  items.reserve(footprints.size());
  for (const Footprint& f : footprints) {
    const Eigen::Quaterniond& q = f.camera_orientation;
    std::vector<common::JsonObject> corners;
    for (int k = 0; k < 4; ++k) {
      common::JsonObject c;
      c.add("point", vec(f.outline[k])).add("source", cornerSourceName(f.corner_source[k]));
      corners.push_back(c);
    }
    common::JsonObject o;
    o.add("sequence", static_cast<double>(f.sequence))
        .add("stamp", f.stamp, 17)
        .add("image", f.image_file)
        .add("source", hitSourceName(f.source))
        .add("camera_position", vec(f.camera_position))
        .add("camera_orientation", std::vector<double>{q.x(), q.y(), q.z(), q.w()})
        .add("hit", vec(f.hit))
        .add("normal", vec(f.normal))
        .add("distance", f.distance)
        .add("incidence", f.incidence)
        .add("resolution_mm_per_px", f.resolution)
        .add("lidar_points", static_cast<double>(f.lidar_points))
        .add("lidar_plane", f.lidar_plane)
        .add("defect", f.defect)
        .add("score", static_cast<double>(f.score))
        .add("label", f.label)
        .add("selected_by_report", f.selected_by_report)
        .add("outline", corners);
    items.push_back(o);
  }
  common::JsonObject c;
  c.add("images", static_cast<double>(counters.images))
      .add("footprints", static_cast<double>(counters.footprints))
      .add("with_mesh", static_cast<double>(counters.with_mesh))
      .add("with_lidar", static_cast<double>(counters.with_lidar))
      .add("corners_on_plane", static_cast<double>(counters.corners_on_plane))
      .add("skipped_bad_pose", static_cast<double>(counters.skipped_bad_pose))
      .add("skipped_bad_camera", static_cast<double>(counters.skipped_bad_camera))
      .add("skipped_no_depth", static_cast<double>(counters.skipped_no_depth))
      .add("skipped_mesh_missed", static_cast<double>(counters.skipped_mesh_missed))
      .add("skipped_no_lidar_points", static_cast<double>(counters.skipped_no_lidar_points))
      .add("skipped_not_kept", static_cast<double>(counters.skipped_not_kept));
  common::JsonObject root;
  root.add("frame", frame).add("counters", c).add("footprints", items);
  const std::string text = root.dump() + "\n";
  common::writeFileAtomically(
      path, [&](std::ostream& out) { out << text; }, false);
}

}  // namespace frames
}  // namespace hull_modelling
