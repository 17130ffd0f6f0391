#pragma once

// Comparison of a model mesh with a reference cloud (for instance a Leica scan):
// cropping to the shared region, alignment, exact point-to-mesh distances and the
// statistics of the field reports.

#include <cstddef>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/json.h"
#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/mesh/align.h"
#include "hull_modelling/mesh/closest_point.h"

namespace hull_modelling {
namespace mesh {

// ---- cropping

/// Bounding box of the finite points (empty box when there are none).
Eigen::AlignedBox3d boundingBox(const std::vector<Eigen::Vector3f>& points);

/// The intersection of two boxes grown by `margin` on every side (empty when
/// they do not overlap).
Eigen::AlignedBox3d sharedRegion(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b,
                                 double margin);

/// The points inside the box (borders included) with all their attributes.
common::PointCloud cropCloud(const common::PointCloud& cloud, const Eigen::AlignedBox3d& box);

/// The triangles whose bounding box overlaps `box`, with the vertices they use
/// (attributes kept). A point inside `box` whose closest point on the mesh is
/// within d keeps the same closest point in a crop to `box` grown by d.
common::TriangleMesh cropMesh(const common::TriangleMesh& mesh, const Eigen::AlignedBox3d& box);

/// The cloud moved by `transform` (points computed in double); normals rotated.
common::PointCloud transformCloud(const common::PointCloud& cloud,
                                  const Eigen::Isometry3d& transform);

// ---- statistics

struct ThresholdStats {
  double threshold = 0.0;  ///< m; points kept have distance <= threshold
  size_t kept = 0;
  double fraction = 0.0;  ///< kept / points with a distance
  double mean = 0.0;      ///< m
  double stddev = 0.0;    ///< m, population standard deviation (divides by kept)
  double median = 0.0;    ///< m; the lower middle value for an even count
  double rms = 0.0;       ///< m
  double max = 0.0;       ///< m, largest kept distance
};

struct Histogram {
  double min = 0.0;  ///< m, start of the first bin
  double max = 0.0;  ///< m, end of the last bin
  std::vector<size_t> counts;
  size_t overflow = 0;  ///< distances above max
  double binWidth() const { return counts.empty() ? 0.0 : (max - min) / counts.size(); }
};

struct DistanceStats {
  size_t points = 0;    ///< distances given
  size_t measured = 0;  ///< finite distances (a point farther than the search limit has none)
  ThresholdStats all;   ///< every measured point (threshold = infinity)
  std::vector<ThresholdStats> thresholds;
  Histogram histogram;
};

/// Statistics of `distances` (non-finite ones are counted as not measured) for
/// each threshold, and a histogram of `bins` bins over [0, histogram_max]
/// (histogram_max <= 0: the 99th percentile of the distances, at most the
/// largest threshold). Throws std::invalid_argument for a threshold that is not
/// a positive number, or bins < 1.
DistanceStats computeStatistics(const std::vector<double>& distances,
                                const std::vector<double>& thresholds, int bins = 20,
                                double histogram_max = 0.0);

/// The field-report table: "Threshold (m) | Average Distance (m) | Standard
/// Deviation (m)" with the points kept, median and RMS beside them.
std::string formatTable(const DistanceStats& stats);
/// A text histogram, one line per bin with its count and a bar.
std::string formatHistogram(const Histogram& histogram, int width = 50);

// ---- parsing of command-line values

/// "xmin,ymin,zmin,xmax,ymax,zmax" (m). Throws std::invalid_argument saying what is wrong.
Eigen::AlignedBox3d parseBox(const std::string& text);
/// "0.5,1,3,5": positive, finite, sorted ascending on return. Throws std::invalid_argument.
std::vector<double> parseThresholds(const std::string& text);
/// "x,y,z" (3 numbers). Throws std::invalid_argument.
Eigen::Vector3d parseVector3(const std::string& text, const std::string& what);
/// "x,y,z,roll,pitch,yaw" (m, degrees), or 16 numbers of a row-major 4x4 matrix.
Eigen::Isometry3d parseTransform(const std::string& text);

// ---- the whole comparison

struct CompareConfig {
  std::optional<Eigen::AlignedBox3d> crop;  ///< in the model's frame
  /// The shared region is the overlap of the two bounding boxes grown by this (m).
  double region_margin = 0.5;
  bool align = true;
  AlignConfig alignment;
  /// model_T_reference to start from (applied before the alignment).
  Eigen::Isometry3d initial = Eigen::Isometry3d::Identity();
  std::vector<double> thresholds = {0.5, 1.0, 3.0, 5.0};
  /// Distances beyond this are not measured (m; infinity: every point).
  double max_distance = std::numeric_limits<double>::infinity();
  int histogram_bins = 20;
  double histogram_max = 0.0;  ///< see computeStatistics
  int threads = 0;             ///< 0: one per core
};

/// Throws std::invalid_argument naming the first bad value.
void validateConfig(const CompareConfig& config);

struct CompareResult {
  bool aligned = false;
  AlignResult alignment;                                                ///< when aligned
  Eigen::Isometry3d model_T_reference = Eigen::Isometry3d::Identity();  ///< initial and alignment
  Eigen::AlignedBox3d region;     ///< where the points were compared, in the model's frame
  size_t reference_points = 0;    ///< valid points given
  size_t model_triangles = 0;     ///< triangles given
  size_t compared_triangles = 0;  ///< after the crops
  common::PointCloud reference;   ///< the compared points in the model's frame
  std::vector<double> distances;  ///< one per point of `reference`; infinity when not measured
  DistanceStats stats;
  double align_seconds = 0.0;
  double distance_seconds = 0.0;
};

/// Reports progress of the named stage ("align", "distances"): done of total.
using CompareProgress = std::function<void(const std::string&, size_t, size_t)>;

/// Crops the model to config.crop, aligns the reference to it (unless
/// config.align is false), crops both to their shared region and the box,
/// measures the distance of every reference point to the mesh and its
/// statistics. Throws std::invalid_argument when the mesh has no triangles, the
/// reference no valid point, or nothing is left after cropping.
CompareResult compareModels(const common::TriangleMesh& model, const common::PointCloud& reference,
                            const CompareConfig& config = CompareConfig(),
                            const CompareProgress& progress = nullptr);

/// Exact distances of many points to the mesh (infinity beyond max_distance or
/// for a non-finite point) on `threads` threads (0: one per core), reporting
/// progress after each chunk. Fastest when neighbouring points are close in space.
std::vector<double> measureDistances(const ClosestPointQuery& query,
                                     const std::vector<Eigen::Vector3f>& points,
                                     double max_distance, int threads,
                                     const std::function<void(size_t, size_t)>& progress = nullptr);

/// A multi-line summary: the transform (4x4 and translation + roll/pitch/yaw in
/// degrees) and the alignment's figures.
std::string formatTransform(const Eigen::Isometry3d& transform);
std::string formatAlignment(const CompareResult& result);

common::JsonObject toJson(const Eigen::Isometry3d& transform);
common::JsonObject toJson(const DistanceStats& stats);
common::JsonObject toJson(const CompareResult& result);

/// The reference cloud with a "distance" scalar field (NaN where not measured).
common::PointCloud withDistances(const common::PointCloud& cloud,
                                 const std::vector<double>& distances);

}  // namespace mesh
}  // namespace hull_modelling
