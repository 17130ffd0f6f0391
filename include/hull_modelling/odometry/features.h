#pragma once

// LOAM-style feature extraction on the scan lines of a LiDAR sweep.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace odometry {

struct FeatureConfig {
  double r_min = 0.5;          ///< m; closer returns are dropped
  double r_max = 80.0;         ///< m; farther returns are dropped
  double robot_radius = 0.55;  ///< m; returns within it belong to the robot
  /// Scan lines of an unorganized cloud without a ring field, split by elevation
  /// over +/- vertical_fov / 2. Organized clouds use their rows, others their ring.
  int scan_lines = 64;
  double vertical_fov = 0.785398;  ///< rad
  int neighbours = 5;              ///< on each side, for the curvature
  int sectors = 6;                 ///< per scan line
  int edges_per_sector = 6;
  double curvature_threshold = 0.005;  ///< LOAM curvature, dimensionless (see curvature())
  bool planes = true;                  ///< also extract planar (surface) points
  int planes_per_sector = 2;
  double plane_threshold = 0.002;
  /// A neighbour whose range differs by more than this fraction starts an
  /// occlusion boundary; the points on the far side of it are not used.
  double occlusion_ratio = 0.1;
  /// Beams nearly parallel to the surface: both neighbours farther than this
  /// fraction of the range.
  double parallel_ratio = 0.05;
  /// Columns allowed between consecutive valid points of a line before they stop
  /// counting as neighbours.
  int max_gap = 2;
  /// Organized sweeps: edges also at the top of what the beams see in each column
  /// (a deck edge, a quay's edge, the top of a post against the sky or a farther
  /// background), at most this many per sector of columns (0: none). Edges along
  /// the scan lines lie on vertical structure; these lie on horizontal edges and
  /// fix the height. Only tops of near-vertical surfaces count: the far end of a
  /// floor seen at grazing incidence moves with the robot. The columns must be
  /// destaggered (one azimuth per column, as ouster-ros publishes them).
  int top_edges_per_sector = 30;
};

struct FeatureSet {
  std::vector<Eigen::Vector3f> edges;  ///< in the sensor frame of each point's own time
  std::vector<float> edge_times;       ///< s after the sweep stamp
  std::vector<uint16_t> edge_lines;    ///< scan line of each edge
  std::vector<Eigen::Vector3f> planes;
  std::vector<float> plane_times;
  size_t usable_points = 0;         ///< valid, within the ranges and outside the robot
  size_t lines = 0;                 ///< scan lines found
  std::vector<size_t> line_points;  ///< usable points of each scan line
  size_t lines_with_edges = 0;
};

/// Extracts edges (and optionally planar points) of one sweep.
FeatureSet extractFeatures(const common::PointCloud& sweep, const FeatureConfig& config);

/// LOAM curvature of point i of a line: |sum over the 2k neighbours of (p_j - p_i)|
/// divided by 2k |p_i|. Zero on a straight line, about 2 * angular step on a
/// right-angled corner.
double curvature(const std::vector<Eigen::Vector3f>& line, size_t i, int k);

}  // namespace odometry
}  // namespace hull_modelling
