#pragma once

// Inspection coverage of the hull mesh by the kept images: per triangle, how
// many images see it and the best ground resolution they give, and the share
// of the hull's area covered at least once and at a required resolution.

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/frames/camera_model.h"

namespace hull_modelling {
namespace mesh {
class RayQuery;
}
namespace frames {

struct Footprint;

struct CoverageConfig {
  double max_distance = 20.0;         ///< m from the camera
  double max_incidence = 1.0472;      ///< rad (60 deg) between the view ray and the surface normal
  double required_resolution = 10.0;  ///< mm per pixel an area must be seen at, at least once
  /// Points tested per triangle: 1 (its centroid) or 4 (the centroids of its
  /// four midpoint sub-triangles, each standing for a quarter of its area).
  /// The image's edges, the distance and the incidence are tested per
  /// sample; occlusion once per triangle and view, by one Embree occlusion
  /// ray to its centroid (a triangle is hidden or not as a whole).
  int samples = 4;
  /// Also count a triangle seen from behind (for meshes whose winding is not
  /// consistent); false: only the side its normal (right-hand winding) faces.
  bool two_sided = false;
  int threads = 0;  ///< 0: one per core

  /// The first problem of the configuration, or "".
  std::string check() const;
};

/// A camera view: its pose in the mesh's frame (optical axes) and calibration.
struct CoverageView {
  Eigen::Isometry3d hull_T_camera = Eigen::Isometry3d::Identity();
  CameraModel camera;
};

/// The views of kept footprints, all taken with `camera`.
std::vector<CoverageView> coverageViews(const std::vector<Footprint>& footprints,
                                        const CameraModel& camera);

struct CoverageResult {
  /// Per triangle: the views that see at least one of its samples.
  std::vector<uint32_t> count;
  /// Per triangle: the best (least) ground resolution, mm per pixel
  /// (distance / (f cos incidence)); infinity where unseen.
  std::vector<float> best_resolution;
  /// Per triangle: the share of its area seen at least once, and seen at the
  /// required resolution (samples / samples per triangle).
  std::vector<float> seen_fraction;
  std::vector<float> resolved_fraction;

  double total_area = 0.0;     ///< m^2
  double covered_area = 0.0;   ///< m^2 seen at least once
  double resolved_area = 0.0;  ///< m^2 seen at the required resolution
  double required_resolution = 0.0;
  size_t views = 0;          ///< views used
  size_t skipped_views = 0;  ///< views with a non-finite or non-rigid pose, or a bad camera
  size_t occlusion_rays = 0;
  double seconds = 0.0;

  double coveredShare() const { return total_area > 0 ? covered_area / total_area : 0.0; }
  double resolvedShare() const { return total_area > 0 ? resolved_area / total_area : 0.0; }
  size_t trianglesSeen() const;
};

/// The mesh's triangles in a grid of cells, for views that see a part of
/// them, and its BVH for the occlusion rays. Thread-safe for compute().
class CoverageMap {
 public:
  /// Throws std::invalid_argument for a mesh without triangles or a bad
  /// configuration, FormatError for a triangle that refers to a missing vertex.
  CoverageMap(const common::TriangleMesh& mesh, const CoverageConfig& config);
  ~CoverageMap();
  CoverageMap(const CoverageMap&) = delete;
  CoverageMap& operator=(const CoverageMap&) = delete;

  /// The coverage of the mesh by these views (each one counted once).
  CoverageResult compute(const std::vector<CoverageView>& views) const;

  const CoverageConfig& config() const { return config_; }
  size_t triangleCount() const;
  /// The ray query over the mesh (for footprints against the same mesh).
  const mesh::RayQuery& rayQuery() const;

 private:
  struct Impl;
  CoverageConfig config_;
  std::unique_ptr<Impl> impl_;
};

enum class CoverageColour {
  kCount,       ///< viridis over 1 .. colour_max_count views
  kResolution,  ///< viridis from 2x the required resolution (dark) to 0 (bright)
};

/// The mesh with one vertex per triangle corner (so that every triangle has
/// its own colour), vertex colours (uncovered triangles grey) and the scalar
/// fields coverage_count and resolution_mm_per_px (NaN where unseen).
common::TriangleMesh coverageMesh(const common::TriangleMesh& mesh, const CoverageResult& result,
                                  CoverageColour colour = CoverageColour::kCount,
                                  uint32_t colour_max_count = 10);
/// coverageMesh() as binary PLY, atomically. Throws IoError.
void writeCoveragePly(const std::string& path, const common::TriangleMesh& mesh,
                      const CoverageResult& result, CoverageColour colour = CoverageColour::kCount,
                      uint32_t colour_max_count = 10);
/// The figures and the configuration as JSON, atomically. Throws IoError.
void writeCoverageJson(const std::string& path, const CoverageResult& result,
                       const CoverageConfig& config);

}  // namespace frames
}  // namespace hull_modelling
