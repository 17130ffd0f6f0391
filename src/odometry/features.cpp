#include "hull_modelling/odometry/features.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace hull_modelling {
namespace odometry {

double curvature(const std::vector<Eigen::Vector3f>& line, size_t i, int k) {
  Eigen::Vector3f sum = Eigen::Vector3f::Zero();
  for (int j = 1; j <= k; ++j) sum += line[i - j] + line[i + j];
  sum -= (2.0f * k) * line[i];
  return sum.norm() / (2.0 * k * line[i].norm());
}

namespace {

struct LinePoint {
  int column;  // position along the line (column or sorted azimuth order)
  size_t index;
};

// Indices of the usable points of each scan line, in order along the line.
std::vector<std::vector<LinePoint>> scanLines(const common::PointCloud& c, const FeatureConfig& f,
                                              size_t* usable) {
  const double r_min = std::max(f.r_min, f.robot_radius);
  const double r_min2 = r_min * r_min, r_max2 = f.r_max * f.r_max;
  auto keep = [&](size_t i) {
    if (!c.isValid(i)) return false;
    const double r2 = c.points[i].squaredNorm();
    return r2 >= r_min2 && r2 <= r_max2;
  };
  std::vector<std::vector<LinePoint>> lines;
  *usable = 0;
  if (c.isOrganized()) {
    lines.resize(c.height);
    for (uint32_t row = 0; row < c.height; ++row) {
      for (uint32_t col = 0; col < c.width; ++col) {
        const size_t i = static_cast<size_t>(row) * c.width + col;
        if (keep(i)) lines[row].push_back(LinePoint{static_cast<int>(col), i});
      }
    }
  } else {
    const bool ring = !c.ring.empty();
    int count = f.scan_lines;
    if (ring) count = c.ring.empty() ? 0 : *std::max_element(c.ring.begin(), c.ring.end()) + 1;
    lines.resize(std::max(count, 1));
    std::vector<std::vector<std::pair<float, size_t>>> by_azimuth(lines.size());
    for (size_t i = 0; i < c.size(); ++i) {
      if (!keep(i)) continue;
      const Eigen::Vector3f& p = c.points[i];
      int line = 0;
      if (ring) {
        line = c.ring[i];
      } else {
        const double el = std::atan2(p.z(), std::hypot(p.x(), p.y()));
        const double step = f.vertical_fov / std::max(1, f.scan_lines - 1);
        line = static_cast<int>(std::lround((0.5 * f.vertical_fov - el) / step));
        if (line < 0 || line >= f.scan_lines) continue;
      }
      by_azimuth[line].emplace_back(-std::atan2(p.y(), p.x()), i);
    }
    for (size_t l = 0; l < lines.size(); ++l) {
      std::sort(by_azimuth[l].begin(), by_azimuth[l].end());
      for (size_t k = 0; k < by_azimuth[l].size(); ++k) {
        lines[l].push_back(LinePoint{static_cast<int>(k), by_azimuth[l][k].second});
      }
    }
  }
  for (const auto& l : lines) *usable += l.size();
  return lines;
}

// The top of each column's near-vertical surfaces: a usable point below the top
// beam with nothing, or something farther by the occlusion ratio, in the two
// beams above, and two usable points below at about its range that rise
// steeply to it.
void addTopEdges(const common::PointCloud& c, const FeatureConfig& f, FeatureSet* out) {
  const double r_min = std::max(f.r_min, f.robot_radius);
  auto range = [&](size_t i) -> double {
    if (!c.isValid(i)) return -1.0;
    const double r = c.points[i].norm();
    return r >= r_min && r <= f.r_max ? r : -1.0;
  };
  const size_t w = c.width;
  const int sectors = std::max(1, f.sectors);
  std::vector<std::pair<uint32_t, size_t>> candidates;  // (row, index) in one sector
  for (int s = 0; s < sectors; ++s) {
    const size_t a = w * s / sectors, b = w * (s + 1) / sectors;
    candidates.clear();
    for (size_t col = a; col < b; ++col) {
      // Not the top beam: what lies above the field of view is unknown.
      for (uint32_t row = 1; row + 2 < c.height; ++row) {
        const size_t i = row * w + col;
        const double r0 = range(i);
        if (r0 < 0) continue;
        // Nothing, or something farther, in the two beams above (one missing
        // return in a surface is a dropout, not its top).
        auto open = [&](double up) { return up < 0 || up - r0 > f.occlusion_ratio * r0; };
        if (!open(range(i - w)) || (row >= 2 && !open(range(i - 2 * w)))) continue;
        const double r1 = range(i + w), r2 = range(i + 2 * w);
        if (r1 < 0 || r2 < 0 || std::abs(r1 - r0) > f.occlusion_ratio * r0 ||
            std::abs(r2 - r1) > f.occlusion_ratio * r1) {
          continue;
        }
        const Eigen::Vector3f d = c.points[i] - c.points[i + 2 * w];
        if (d.z() < 2.0f * d.head<2>().norm()) continue;  // not steep
        candidates.emplace_back(row, i);
      }
    }
    // Spread the picks evenly over the sector's candidates.
    const size_t n = candidates.size(), m = static_cast<size_t>(f.top_edges_per_sector);
    for (size_t k = 0; k < std::min(n, m); ++k) {
      const auto& [row, i] = candidates[n <= m ? k : k * n / m];
      // The edge lies anywhere up to the next beam: half a row step up is its
      // expected place (the last return alone is low by that on average).
      out->edges.push_back(c.points[i] + 0.5f * (c.points[i] - c.points[i + w]));
      out->edge_times.push_back(c.time.empty() ? 0.f : static_cast<float>(c.time[i]));
      out->edge_lines.push_back(static_cast<uint16_t>(row));
    }
  }
}

}  // namespace

FeatureSet extractFeatures(const common::PointCloud& c, const FeatureConfig& f) {
  FeatureSet out;
  const int k = std::max(1, f.neighbours);
  const std::vector<std::vector<LinePoint>> lines = scanLines(c, f, &out.usable_points);
  std::vector<Eigen::Vector3f> pts;
  std::vector<double> curv, range;
  std::vector<uint8_t> blocked;  // 1: unreliable or suppressed
  std::vector<size_t> order;
  out.line_points.resize(lines.size());
  for (size_t line_index = 0; line_index < lines.size(); ++line_index) {
    const std::vector<LinePoint>& line = lines[line_index];
    const size_t n = line.size();
    out.line_points[line_index] = n;
    if (n == 0) continue;
    ++out.lines;
    if (n < static_cast<size_t>(2 * k + 1)) continue;
    pts.resize(n);
    range.resize(n);
    for (size_t i = 0; i < n; ++i) {
      pts[i] = c.points[line[i].index];
      range[i] = pts[i].norm();
    }
    blocked.assign(n, 0);
    curv.assign(n, 0.0);
    // Points whose neighbourhood spans a gap of missing returns are not used.
    for (size_t i = 0; i < n; ++i) {
      if (i < static_cast<size_t>(k) || i + k >= n) {
        blocked[i] = 1;
        continue;
      }
      if (line[i + k].column - line[i - k].column > 2 * k * f.max_gap) blocked[i] = 1;
    }
    for (size_t i = 1; i + 1 < n; ++i) {
      // Occlusion boundary: the far side of a depth jump is hidden, not an edge.
      const double ratio = f.occlusion_ratio;
      if (range[i + 1] - range[i] > ratio * range[i] &&
          line[i + 1].column - line[i].column <= f.max_gap) {
        for (int j = 1; j <= k && i + j < n; ++j) blocked[i + j] = 1;
      } else if (range[i] - range[i + 1] > ratio * range[i + 1] &&
                 line[i + 1].column - line[i].column <= f.max_gap) {
        for (int j = 0; j < k && i >= static_cast<size_t>(j); ++j) blocked[i - j] = 1;
      }
      // A beam nearly parallel to the surface: both neighbours far away.
      const double lim = f.parallel_ratio * range[i];
      if ((pts[i + 1] - pts[i]).norm() > lim && (pts[i] - pts[i - 1]).norm() > lim) blocked[i] = 1;
    }
    for (size_t i = k; i + k < n; ++i) curv[i] = curvature(pts, i, k);

    bool line_has_edges = false;
    const int sectors = std::max(1, f.sectors);
    const size_t first = k, last = n - k;  // usable range [first, last)
    for (int s = 0; s < sectors; ++s) {
      const size_t a = first + (last - first) * s / sectors;
      const size_t b = first + (last - first) * (s + 1) / sectors;
      if (b <= a) continue;
      order.resize(b - a);
      std::iota(order.begin(), order.end(), a);
      std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return curv[x] > curv[y]; });
      auto suppress = [&](size_t i) {
        blocked[i] = 1;
        for (int j = 1; j <= k; ++j) {
          if (i + j < n && line[i + j].column - line[i + j - 1].column <= f.max_gap)
            blocked[i + j] = 1;
          if (i >= static_cast<size_t>(j) &&
              line[i - j + 1].column - line[i - j].column <= f.max_gap) {
            blocked[i - j] = 1;
          }
        }
      };
      int picked = 0;
      for (size_t i : order) {
        if (picked >= f.edges_per_sector || curv[i] < f.curvature_threshold) break;
        if (blocked[i]) continue;
        out.edges.push_back(pts[i]);
        out.edge_times.push_back(c.time.empty() ? 0.f : static_cast<float>(c.time[line[i].index]));
        out.edge_lines.push_back(static_cast<uint16_t>(line_index));
        suppress(i);
        ++picked;
        line_has_edges = true;
      }
      if (!f.planes) continue;
      picked = 0;
      for (auto it = order.rbegin(); it != order.rend(); ++it) {
        const size_t i = *it;
        if (picked >= f.planes_per_sector || curv[i] > f.plane_threshold) break;
        if (blocked[i]) continue;
        out.planes.push_back(pts[i]);
        out.plane_times.push_back(c.time.empty() ? 0.f : static_cast<float>(c.time[line[i].index]));
        suppress(i);
        ++picked;
      }
    }
    if (line_has_edges) ++out.lines_with_edges;
  }
  if (f.top_edges_per_sector > 0 && c.isOrganized() && c.height >= 3) addTopEdges(c, f, &out);
  return out;
}

}  // namespace odometry
}  // namespace hull_modelling
