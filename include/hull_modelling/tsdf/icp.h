#pragma once

// ICP against the TSDF: before a sweep is integrated, its points, placed with
// the (corrected) odometry pose, are pulled onto the zero level set of the map.
//
// Each point q = T p is matched to the surface through the TSDF distance D(q)
// and gradient g(q) interpolated from the 8 voxels around it (sampleDistance);
// the residual is the point-to-plane distance r = D / |g| along n = g / |g|.
// Gauss-Newton on the 6-DoF pose (rotation about the centroid of the points)
// minimises the Cauchy cost of the residuals (iteratively reweighted, each step
// halved while the cost would rise). Directions of the pose that the points do
// not observe (a flat wall slides along itself, a smooth hull along its length)
// are left unchanged: each step is taken only in the eigen-directions of the
// normalised Gauss-Newton Hessian whose eigenvalue reaches `min_observability`.
//
// A solution is rejected, and the initial pose kept, when too few points match,
// fewer than `min_constrained_directions` directions are observed, the step is
// larger than the limits, or the robust cost did not improve.
//
// Usage (offline_model and the tsdf_mapper node), per sweep:
//   IcpCorrection correction;                      // world <- odom, starts at identity
//   TsdfIcp icp(layer, icp_config);
//   TsdfIntegrator integrator(&layer, integrator_config);
//   integrateWithIcp(sweep, odom_T_sensor_at, &icp, &correction, &integrator);
//   publish correction.apply(odom_T_base) as the corrected odometry.

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"

namespace hull_modelling {
namespace tsdf {

/// Parameters of the ICP; the names, prefixed with `icp_`, are the parameters
/// of config/tsdf_mapper.yaml and (with dashes) the options of offline_model.
struct TsdfIcpConfig {
  /// icp_enabled: align each sweep before integrating it.
  bool enabled = true;
  /// icp_min_map_sweeps: ICP starts once this many sweeps have been integrated (a
  /// map of one or two sweeps is too sparse to align to).
  int min_map_sweeps = 10;
  /// icp_iterations: Gauss-Newton iterations at most.
  int iterations = 15;
  /// icp_max_points: the sweep's valid points are subsampled (every k-th) to at most this many.
  int max_points = 1000;
  /// icp_min_range, icp_max_range: only points in this range from the sensor are used, m.
  float min_range = 0.55f;
  float max_range = 50.0f;
  /// icp_min_weight: a voxel takes part in the interpolation only with at least this
  /// weight (the integrator adds 1 / range^2 per ray: 0.01 at 10 m).
  float min_weight = 1e-4f;
  /// icp_max_correspondence_distance: points farther from the surface (|r|) are
  /// unmatched, m. The TSDF holds distances up to the integrator's truncation
  /// distance (3.5 voxels by default): beyond it nothing is matched anyway.
  float max_correspondence_distance = 0.4f;
  /// icp_robust_scale: scale of the Cauchy weight w = 1 / (1 + (r / scale)^2), m.
  float robust_scale = 0.1f;
  /// icp_min_points: fewer matched points: rejected.
  int min_points = 100;
  /// icp_min_inlier_fraction: fewer matched / used points at the solution: rejected.
  double min_inlier_fraction = 0.25;
  /// icp_min_observability: a pose direction is observed when the eigenvalue of the
  /// normalised Hessian along it reaches this (1: every point's normal lies along it;
  /// rotations are scaled by the RMS distance of the points from their centroid).
  double min_observability = 0.01;
  /// icp_min_constrained_directions: fewer observed directions (of 6): rejected.
  int min_constrained_directions = 3;
  /// icp_max_translation_step: a larger move of the points' centroid: rejected, m.
  double max_translation_step = 0.5;
  /// icp_max_rotation_step: a larger rotation: rejected, rad.
  double max_rotation_step = 0.1;
  /// icp_convergence_translation, icp_convergence_rotation: iterations stop when a
  /// step moves less than this (m, rad).
  double convergence_translation = 1e-3;
  double convergence_rotation = 1e-4;
  /// icp_threads: threads that evaluate the residuals (>= 1). One by default: an
  /// evaluation of 1000 points is shorter than starting a thread on a busy machine.
  int threads = 1;
};

/// The TSDF distance and its gradient at a point.
struct DistanceSample {
  float distance = 0.0f;                               ///< m
  Eigen::Vector3f gradient = Eigen::Vector3f::Zero();  ///< m / m
};

/// The distance and gradient at p from the 8 voxel centres around it: trilinear
/// interpolation when all 8 are observed (weight > 0 and >= min_weight), the
/// least-squares plane through them when 5 to 7 are (a sparse sweep leaves
/// gaps), nullopt with fewer.
std::optional<DistanceSample> sampleDistance(const TsdfLayer& layer, const Eigen::Vector3f& p,
                                             float min_weight);

struct TsdfIcpResult {
  enum class Status {
    kAccepted,
    kTooFewPoints,   ///< too few usable points in the sweep, or matched at the start
    kTooFewInliers,  ///< too few points matched at the solution
    kDegenerate,     ///< fewer than min_constrained_directions observed
    kStepTooLarge,   ///< the solution moved more than the step limits
    kNotImproved,    ///< the robust cost did not decrease
  };
  static constexpr size_t kStatusCount = 6;

  /// world_T_sensor: the refined pose when accepted, else the initial pose.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  /// The solution found, accepted or not.
  Eigen::Isometry3d solution = Eigen::Isometry3d::Identity();
  bool accepted = false;
  Status status = Status::kTooFewPoints;
  std::string reason;         ///< empty when accepted
  size_t points = 0;          ///< points used (after subsampling)
  size_t matched_before = 0;  ///< matched at the initial pose
  size_t matched = 0;         ///< matched at the solution
  int iterations = 0;
  int constrained_directions = 0;  ///< observed pose directions at the solution (0..6)
  /// RMS point-to-surface distance over the used points, each unmatched point
  /// counted at max_correspondence_distance, at the initial pose and the solution, m.
  double residual_before = 0.0;
  double residual_after = 0.0;
  double translation_step = 0.0;  ///< move of the points' centroid, m
  double rotation_step = 0.0;     ///< rad
  double seconds = 0.0;           ///< wall time of align()
};

/// A short name of a status ("accepted", "too few points", ...).
const char* statusName(TsdfIcpResult::Status status);

/// Aligns clouds to a TSDF layer. The layer must outlive the object; align() only
/// reads it (no other thread may write it meanwhile).
class TsdfIcp {
 public:
  /// Throws std::invalid_argument for a configuration out of range.
  TsdfIcp(const TsdfLayer& layer, const TsdfIcpConfig& config);

  /// Refines world_T_sensor for points given in the sensor frame (already
  /// deskewed). Non-finite points are skipped. Throws std::invalid_argument for a
  /// non-finite initial pose.
  TsdfIcpResult align(const std::vector<Eigen::Vector3f>& points_sensor,
                      const Eigen::Isometry3d& world_T_sensor) const;
  /// The same for the valid points of a (deskewed) sweep.
  TsdfIcpResult align(const common::PointCloud& sweep,
                      const Eigen::Isometry3d& world_T_sensor) const;

  const TsdfIcpConfig& config() const { return config_; }
  const TsdfLayer& layer() const { return layer_; }

 private:
  const TsdfLayer& layer_;
  TsdfIcpConfig config_;
};

/// The correction accumulated from accepted ICP solutions:
///   world_T_x (corrected) = correction * odom_T_x (odometry),
/// for any body or sensor frame x. Starts at the identity.
class IcpCorrection {
 public:
  const Eigen::Isometry3d& correction() const { return correction_; }
  /// The corrected pose of an odometry pose.
  Eigen::Isometry3d apply(const Eigen::Isometry3d& odom_T_x) const {
    return correction_ * odom_T_x;
  }
  /// Sets the correction so that odom_T_x maps to world_T_x:
  /// correction = world_T_x * odom_T_x^-1.
  void update(const Eigen::Isometry3d& odom_T_x, const Eigen::Isometry3d& world_T_x);
  /// Counts the result and, when it was accepted, updates the correction with its
  /// pose; odom_T_sensor is the odometry pose its initial pose was made from.
  /// Returns result.accepted.
  bool update(const TsdfIcpResult& result, const Eigen::Isometry3d& odom_T_sensor);

  size_t accepted() const { return counts_[0]; }
  size_t rejected() const;
  size_t count(TsdfIcpResult::Status status) const { return counts_[static_cast<size_t>(status)]; }
  /// Sweeps integrated so far (integrateWithIcp counts them; ICP waits for
  /// TsdfIcpConfig::min_map_sweeps).
  size_t integratedSweeps() const { return integrated_sweeps_; }
  void countIntegratedSweep() { ++integrated_sweeps_; }
  /// "12 accepted, 3 rejected (2 degenerate, 1 not improved)".
  std::string summary() const;
  /// Back to the identity, all counters cleared.
  void reset();

 private:
  Eigen::Isometry3d correction_ = Eigen::Isometry3d::Identity();
  std::array<size_t, TsdfIcpResult::kStatusCount> counts_{};
  size_t integrated_sweeps_ = 0;
};

struct IcpIntegrationResult {
  bool icp_run = false;    ///< false without ICP or before min_map_sweeps were integrated
  TsdfIcpResult icp;       ///< when icp_run
  IntegrationStats stats;  ///< of the integration
  /// Corrected world_T_sensor at the sweep's stamp, as integrated.
  Eigen::Isometry3d world_T_sensor = Eigen::Isometry3d::Identity();
};

/// One mapping step: deskews the sweep with odom_T_sensor_at, aligns it (when
/// `icp` is given, enabled, and min_map_sweeps sweeps with rays were integrated
/// before) from correction * odom_T_sensor(stamp),
/// updates the correction, and integrates the sweep along
/// correction * odom_T_sensor(t). `icp` must read the integrator's layer.
/// Exceptions of the pose function (no pose) propagate before the layer changes.
IcpIntegrationResult integrateWithIcp(const common::PointCloud& sweep,
                                      const SensorPoseFunction& odom_T_sensor_at,
                                      const TsdfIcp* icp, IcpCorrection* correction,
                                      TsdfIntegrator* integrator);

}  // namespace tsdf
}  // namespace hull_modelling
