#pragma once

// LiDAR-only edge odometry in the manner of LiODOM: LOAM edges of each sweep are
// registered point-to-line against a local map extracted from an unoptimised
// global map of edges, with a constant-velocity motion prior.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/odometry/edge_map.h"
#include "hull_modelling/odometry/features.h"

namespace hull_modelling {
namespace odometry {

struct OdometryConfig {
  FeatureConfig features;
  /// base_link_T_sensor: where the LiDAR sits on the robot.
  Eigen::Isometry3d base_T_sensor = Eigen::Isometry3d::Identity();

  double map_cell_size = 10.0;     ///< m, cells of the global map hash
  double map_voxel_size = 0.2;     ///< m, one edge point per voxel
  double local_map_radius = 50.0;  ///< m around the robot
  /// The local map is rebuilt after the robot moved this far (m) or turned this
  /// much (rad) since the last rebuild, or after this many sweeps.
  double local_map_update_distance = 1.0;
  double local_map_update_angle = 0.2;
  int local_map_update_sweeps = 5;
  /// Map updates run in their own thread, so a slow update never delays the pose.
  bool asynchronous_mapping = true;

  int neighbours = 8;                   ///< k of the line (and plane) fits
  double max_neighbour_distance = 1.0;  ///< m; farther neighbours mean no correspondence
  double linearity = 3.0;               ///< largest / second eigenvalue of a line fit
  double planarity = 0.1;               ///< smallest / second eigenvalue of a plane fit (at most)
  /// Standard deviation of the neighbours across a fitted line or plane (at most)
  /// and along its extent (at least), m.
  double max_fit_spread = 0.05;
  double min_fit_extent = 0.1;
  int association_passes = 2;          ///< re-association passes per sweep
  int solver_iterations = 5;           ///< Ceres iterations per pass
  double correspondence_sigma = 0.05;  ///< m, expected point-to-line/plane distance
  double robust_loss = 0.1;            ///< m, Cauchy loss scale
  double near_range = 20.0;            ///< m; weight 1 / (1 + range / near_range)
  /// Consistency of the map: each map point keeps the running mean square of the
  /// residuals of the correspondences it took part in (m^2), moved towards each
  /// sweep's value by consistency_rate; a correspondence then weighs
  /// sigma^2 / (sigma^2 + the mean score of its neighbours), sigma being
  /// consistency_sigma (m). Parts of the scene that move against the rest (the
  /// quays seen from a rolling ship) fade out of the registration. 0 disables
  /// it (the default: on simulated surveys in waves it helped on one seed and
  /// hurt on others; calm water and the tank were unchanged within 1 cm).
  double consistency_sigma = 0.0;
  double consistency_rate = 0.05;         ///< in (0, 1]
  double prior_translation_sigma = 0.03;  ///< m, constant-velocity prior per sweep
  double prior_rotation_sigma = 0.01;     ///< rad
  size_t min_edges = 40;                  ///< fewer edges: warn and follow the motion prior
  /// A direction of the pose is weak when the scene's correspondences fix it less
  /// than this fraction of what the motion prior does (a flat wall or hull side:
  /// the position along it); the result reports it. 0: not checked.
  double weak_direction_ratio = 1.0;
  bool deskew = true;
  /// Register once more (one association pass) after deskewing with the motion
  /// found, when it differs from the predicted one by more than 5 mm.
  bool refine_after_deskew = true;
  int threads = 1;  ///< Ceres threads
};

/// Degrees of freedom of a registration that the scene fixes less than the motion prior.
struct WeakDirections {
  int count = 0;  ///< of the 6
  /// The weakest: a unit axis (in the frame of the information matrix's axes) and
  /// whether it is a rotation about it or a position along it.
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  bool rotation = false;
  double ratio = 0.0;  ///< scene / prior information along the weakest direction
};

/// Weak directions of a 6x6 information matrix of a pose perturbation
/// [rotation (rad), translation (m)] given the prior's standard deviations: the
/// eigen directions of the information whitened by the prior whose eigenvalue
/// is below `threshold`. The axis is told in the frame `to_frame` rotates the
/// information's axes into.
WeakDirections weakDirections(const Eigen::Matrix<double, 6, 6>& information, double sigma_rotation,
                              double sigma_translation, double threshold,
                              const Eigen::Matrix3d& to_frame = Eigen::Matrix3d::Identity());

struct OdometryResult {
  enum class Status {
    kTracking,     ///< registered against the map
    kFirst,        ///< first sweep: starts the map
    kFeatureless,  ///< too few edges: the pose follows the motion prior
    kSkipped,      ///< no usable point: nothing changed
    kReset,        ///< time went backwards: restarted from this sweep
  };
  Status status = Status::kSkipped;
  double stamp = 0.0;
  Eigen::Isometry3d odom_T_base = Eigen::Isometry3d::Identity();
  size_t edges = 0, planes = 0, correspondences = 0;
  /// Tracking: what the scene fixes less than the motion prior (axis in base_link).
  WeakDirections weak;
  double seconds = 0.0;  ///< processing time
  std::string message;   ///< why a sweep was skipped or featureless, or what is weak
};

class LidarOdometry {
 public:
  explicit LidarOdometry(const OdometryConfig& config);
  ~LidarOdometry();
  LidarOdometry(const LidarOdometry&) = delete;
  LidarOdometry& operator=(const LidarOdometry&) = delete;

  /// Estimates the pose of base_link at the sweep's stamp (its first column).
  OdometryResult process(const common::PointCloud& sweep);
  /// Forgets the map and the trajectory; the next sweep starts a new odom frame.
  void reset();

  const common::Trajectory& trajectory() const { return trajectory_; }
  /// Waits until every queued map update is done (asynchronous mapping).
  void waitForMapping();
  /// Every edge point of the global map (odom frame).
  std::vector<Eigen::Vector3f> mapPoints() const;
  /// The points of the local map now used for registration.
  std::vector<Eigen::Vector3f> localMapPoints() const;
  /// The last sweep's edges, deskewed, in the odom frame.
  const std::vector<Eigen::Vector3f>& lastEdges() const { return last_edges_; }
  const OdometryConfig& config() const { return config_; }

 private:
  struct LocalMaps {
    std::shared_ptr<LocalMap> edges, planes;
  };
  /// Squared residuals (m^2) of the last registration, once per neighbour used.
  struct Residuals {
    std::vector<uint32_t> edge_index, plane_index;  ///< into the local maps
    std::vector<float> edge_r2, plane_r2;
  };
  struct Job {
    std::vector<Eigen::Vector3f> edges, planes;
    /// Map points and the squared residuals their scores move towards.
    std::vector<Eigen::Vector3f> scored_edges, scored_planes;
    std::vector<float> edge_r2, plane_r2;
    Eigen::Vector3f centre;
    bool rebuild = false;
    bool replace = false;  ///< clear the maps first
  };
  size_t solve(const std::vector<Eigen::Vector3f>& edges,
               const std::vector<Eigen::Vector3f>& planes, const LocalMaps& maps,
               const Eigen::Isometry3d& prior, double prior_scale, int passes,
               Eigen::Isometry3d* pose, Residuals* residuals = nullptr,
               Eigen::Matrix<double, 6, 6>* information = nullptr) const;
  /// Moves the scores of the local maps' points towards the residuals and
  /// queues the same change for the global maps.
  void scoreMap(const Residuals& residuals, const LocalMaps& maps, Job* job) const;
  void runJob(const Job& job);
  void mappingLoop();
  LocalMaps currentLocalMaps() const;

  OdometryConfig config_;
  common::Trajectory trajectory_;
  std::vector<Eigen::Isometry3d> sensor_poses_;  ///< odom_T_sensor per tracked sweep
  std::vector<Eigen::Vector3f> last_edges_;
  FeatureSet first_sweep_;  ///< raw features of the first sweep, until the second
  Eigen::Isometry3d last_rebuild_pose_ = Eigen::Isometry3d::Identity();
  int sweeps_since_rebuild_ = 0;

  mutable std::mutex map_mutex_;  // guards the maps, local_maps_ and jobs_
  EdgeMap edge_map_, plane_map_;
  LocalMaps local_maps_;
  std::vector<Job> jobs_;
  std::condition_variable jobs_cv_;
  bool stop_ = false;
  bool job_running_ = false;
  std::thread mapping_thread_;
};

}  // namespace odometry
}  // namespace hull_modelling
