#pragma once

// Projective TSDF integration by exact ray casting (Amanatides-Woo traversal),
// in the manner of voxblox's "simple" integrator, made for a LiDAR.
//
// For every point p seen from the sensor origin o, the voxels along the ray
// from truncation before p (or, when carving, all the way from o) to the end of
// the band behind it (behind_truncation_voxels) are updated
// with the projective signed distance sdf = |p - o| - (c - o) . (p - o) / |p - o|
// of their centre c (positive in front of the surface) as a weighted average:
//   D = (W * D + w * min(sdf, truncation)) / (W + w),  W = min(W + w, max_weight).
// With normal_distance, a point of an organized sweep whose surface normal n
// (towards the sensor) can be estimated from its grid neighbours gives instead
// the distance to its tangent plane, sdf = n . (c - p), to the voxels within
// +truncation in front and behind_truncation behind it along n.
//
// Both cores: each thread walks the rays in input order and applies only the
// updates of the blocks it owns (blocks are shared out by index), so every voxel
// sees the same updates in the same order whatever the thread count, and the
// result is bit-for-bit the same with 1 or N threads.

#include <cstddef>
#include <functional>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/tsdf/layer.h"

namespace hull_modelling {
namespace tsdf {

struct IntegratorConfig {
  /// Truncation distance in voxels (truncation = truncation_voxels * voxel size).
  float truncation_voxels = 3.5f;
  /// With a normal (normal_distance), the band ends this many voxels behind the
  /// surface (at most truncation_voxels; 0: at the truncation distance). A short
  /// band keeps the rays that hit one side of a thin part (railings, posts) from
  /// marking the free space on its other side as behind a surface. So does the
  /// projective distance of a return whose normal was rejected because a grid
  /// neighbour lay off its tangent plane (an edge, a thin part). Other projective
  /// distances (no normal found, unorganized points) keep the whole truncation
  /// behind the surface: a short band would cut into surfaces seen obliquely.
  float behind_truncation_voxels = 0.0f;
  /// Points farther than this from the sensor are dropped, m.
  float max_range = 50.0f;
  /// Points closer than this belong to the robot and are dropped, m (min range).
  float robot_radius = 0.55f;
  /// Nothing is integrated until the sensor origin first climbs above this height
  /// (z in the world frame; the pipelines count it from the first sweep, the
  /// take-off point), so the take-off ground stays out of the model, m...
  float height_threshold = 1.5f;
  /// ...or until it is this far (horizontally) from where it was at the first
  /// cloud: a run that begins in flight (a bag recorded after take-off) has no
  /// take-off to keep out and is mapped once the robot has moved on, m (0: off).
  float takeoff_radius = 3.0f;
  /// Cap on a voxel's accumulated weight (lets the map follow slow changes).
  float max_weight = 1000.0f;
  /// Measurement weight 1 / max(range, weight_min_range)^2: near returns count
  /// more; the clip keeps the weight at most 1 / weight_min_range^2, m.
  float weight_min_range = 1.0f;
  /// Behind the surface the weight drops off linearly from one voxel behind it
  /// (half the band at most) to zero at the end of the band. Off in forLidar():
  /// with range noise spreading the returns across the surface, the lighter
  /// samples behind it set the zero level up to a few millimetres behind the
  /// returns, and ICP against the map, which pulls each sweep onto it, drifts.
  bool weight_drop_off = true;
  /// In an organized sweep (integrateSweep), the signed distance of a voxel is
  /// its distance to the plane through the point whose normal comes from the
  /// neighbouring returns in the grid (exact for a plane even where a voxel sees
  /// rays on one side only, as at the border of a view); the projective distance
  /// where no normal is found and for unorganized points. (The gradient of a
  /// projective field follows the rays, which also gives ICP against the map
  /// (TsdfIcp) a spurious constraint along a smooth hull.)
  bool normal_distance = false;
  /// A grid neighbour takes part in the normal when its range differs from the
  /// point's by at most this fraction of the range (else: a depth edge).
  float normal_max_range_jump = 0.05f;
  /// Normals more oblique to the ray than this (cosine of the incidence angle)
  /// are not trusted: the projective distance is used.
  float normal_min_cos_incidence = 0.1f;
  /// Nor is a normal with a grid neighbour farther than this from the point's
  /// tangent plane (an edge, a thin part, the next stair tread), in voxels.
  float normal_max_off_plane_voxels = 0.5f;
  /// With normal_distance, each return with a normal also stands for its share
  /// of the surface: the parallelogram on its tangent plane halfway to its grid
  /// neighbours, cast as parallel rays a voxel apart. Far returns, spaced wider
  /// than a voxel, then leave no gaps between them.
  bool normal_footprint = false;
  /// The footprint spans at most this many voxels between neighbours (a wider
  /// spacing, as at grazing incidence far away, is filled this far only).
  float footprint_max_voxels = 3.0f;
  /// Also update (carve) the free space along the whole ray from the sensor.
  bool carve_free_space = false;
  /// Worker threads (>= 1).
  int threads = 2;

  /// The configuration for organized LiDAR sweeps that the node and the offline
  /// tools start from, with or without ICP against the map: distances along the
  /// grid normals over each return's footprint, with a band of one voxel behind
  /// the surface, without the weight drop-off (bench_tsdf and bench_tsdf_icp:
  /// sharper and more complete than distances along the rays, at every range,
  /// with true poses and along our odometry with ICP).
  static IntegratorConfig forLidar() {
    IntegratorConfig c;
    c.normal_distance = true;
    c.normal_footprint = true;
    c.behind_truncation_voxels = 1.0f;  // used by distances along a normal only
    c.weight_drop_off = false;
    return c;
  }
};

struct IntegrationStats {
  size_t points = 0;                ///< points given
  size_t integrated = 0;            ///< rays cast
  size_t skipped_invalid = 0;       ///< NaN / non-finite (or, in a sweep, invalid) points
  size_t skipped_too_close = 0;     ///< within robot_radius
  size_t skipped_too_far = 0;       ///< beyond max_range
  size_t skipped_below_height = 0;  ///< points of clouds taken before the height threshold
  size_t voxel_updates = 0;         ///< voxel updates applied
};

/// The share of the surface a return stands for (IntegratorConfig::
/// normal_footprint), on its tangent plane: point + u a + v b for u, v in
/// [lo, hi], a and b one grid step along the row and the column, lo -1/2 (hi
/// 1/2) towards a neighbour that took part in the normal, else 0; the ray alone
/// when a and b are zero. Far away, along a direction with such a neighbour on
/// one side only, `open` (u, v; 0: none) is a little past the return on the
/// other side: the free space up to there is observed in front of the plane,
/// nothing behind it.
struct Footprint {
  Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero();
  Eigen::Vector2f lo = Eigen::Vector2f::Zero(), hi = Eigen::Vector2f::Zero();  ///< u, v
  Eigen::Vector2f open = Eigen::Vector2f::Zero();                              ///< u, v
};

class TsdfIntegrator {
 public:
  /// world_T_sensor(t) for an absolute time t, s.
  using PoseFunction = std::function<Eigen::Isometry3d(double)>;

  /// The layer must outlive the integrator. Throws std::invalid_argument for a
  /// null layer or a configuration out of range.
  TsdfIntegrator(TsdfLayer* layer, const IntegratorConfig& config);

  /// Integrates points given in the sensor frame, seen from the sensor at
  /// world_T_sensor. `intensity` and `colors`, when given, hold one value per
  /// point and are fused with the same weights.
  IntegrationStats integrate(const Eigen::Isometry3f& world_T_sensor,
                             const std::vector<Eigen::Vector3f>& points_sensor,
                             const std::vector<float>* intensity = nullptr,
                             const std::vector<common::Rgb>* colors = nullptr);

  /// Integrates a LiDAR sweep with motion compensation: each point is placed with
  /// the sensor pose at its own time (stamp + time[i]) and cast from where the
  /// sensor was at that time. Without a time attribute every point takes the
  /// pose at the stamp. The height threshold is checked at the stamp. Invalid
  /// points (NaN or at the origin) are skipped and counted. Throws
  /// common::FormatError for an attribute whose size disagrees with the points;
  /// exceptions of the pose function propagate, before the layer is touched.
  IntegrationStats integrateSweep(const common::PointCloud& sweep,
                                  const PoseFunction& world_T_sensor_at);

  /// Where the robot took off (the sensor's position in the world frame), from
  /// which takeoff_radius counts; by default where it was at the first cloud.
  void setTakeOffPoint(const Eigen::Vector3f& sensor_origin) {
    first_origin_ = sensor_origin.head<2>();
    has_first_origin_ = true;
  }
  /// Whether the sensor has been above the height threshold (integration started).
  bool integrationStarted() const { return started_; }
  /// Forgets that integration started (the layer itself is left alone).
  void reset() {
    started_ = false;
    has_first_origin_ = false;
  }

  const IntegratorConfig& config() const { return config_; }
  TsdfLayer* layer() const { return layer_; }
  float truncationDistance() const { return truncation_; }

 private:
  /// One ray: the point and the sensor origin it was seen from (world frame).
  struct Ray {
    Eigen::Vector3f origin;
    Eigen::Vector3f point;
    Eigen::Vector3f normal;  ///< unit, towards the sensor; zero: projective distance
    Footprint footprint;
    float range;
    float weight;
    float behind;   ///< the band ends this far behind the surface, m
    size_t source;  ///< index of the point in the input
  };

  /// Checks the height threshold; false (and counts) while it is not reached.
  bool checkHeight(const Eigen::Vector3f& sensor_origin, size_t n, IntegrationStats* stats);
  /// Range checks of one point; false (and counts) when it is dropped.
  bool keepRange(float range, IntegrationStats* stats) const;
  /// The band behind the surface is short (behind_) with a normal or with
  /// `short_band`, else the whole truncation.
  void addRay(const Eigen::Vector3f& origin, const Eigen::Vector3f& point, float range,
              size_t source, const Eigen::Vector3f& normal = Eigen::Vector3f::Zero(),
              const Footprint& footprint = Footprint(), bool short_band = false);
  /// The unit surface normal at point i of an organized sweep (sensor frame,
  /// towards the sensor) from its grid neighbours, and its footprint (sensor
  /// frame); zero when none is found, with `off_plane` set when it was rejected
  /// for a neighbour off its tangent plane.
  Eigen::Vector3f gridNormal(const common::PointCloud& sweep, size_t i, float range,
                             Footprint* footprint, bool* off_plane) const;
  void castRays(const std::vector<float>* intensity, const std::vector<common::Rgb>* colors,
                IntegrationStats* stats);

  TsdfLayer* layer_;
  IntegratorConfig config_;
  float truncation_;
  float behind_;
  bool started_ = false;
  bool has_first_origin_ = false;
  Eigen::Vector2f first_origin_ = Eigen::Vector2f::Zero();  ///< x, y of the first cloud's sensor
  std::vector<Ray, Eigen::aligned_allocator<Ray>> rays_;    ///< scratch, reused between calls
};

}  // namespace tsdf
}  // namespace hull_modelling
