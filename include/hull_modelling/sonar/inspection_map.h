#pragma once

// The acoustic inspection map: sonar returns in the world frame accumulate in a
// voxel grid where a voxel is occupied only once enough points fell into it (a
// lone outlier makes no voxel), kept as an OctoMap for rviz and `.bt` files,
// beside the dense cloud of the returns, voxel-filtered so that it stays
// bounded however long the survey.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace sonar {

struct InspectionMapConfig {
  double resolution = 0.1;  ///< m, voxel edge of the map
  /// Points a voxel needs to be occupied; 0: from the resolution, as about the
  /// points one ping puts in a voxel it crosses at the inspection range (a fan
  /// of 256 beams over 130 degrees spaces its returns about 2 cm apart at 1 to
  /// 2 m): max(2, round(resolution / 0.02)), 5 at 0.1 m.
  int min_points = 0;
  /// m, cell of the dense cloud's voxel filter: one point (the mean) per cell.
  double cloud_resolution = 0.02;

  /// Throws std::invalid_argument naming the first bad value.
  void validate() const;
  /// min_points, or its value from the resolution when 0.
  int minPoints() const;
};

struct OccupiedVoxel {
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  uint32_t hits = 0;  ///< points that fell into it
};

class InspectionMap {
 public:
  /// Throws std::invalid_argument for a bad config.
  explicit InspectionMap(const InspectionMapConfig& config = InspectionMapConfig());
  ~InspectionMap();
  InspectionMap(const InspectionMap&) = delete;
  InspectionMap& operator=(const InspectionMap&) = delete;

  const InspectionMapConfig& config() const { return config_; }

  /// Adds points in the world frame (non-finite ones are skipped); returns how
  /// many voxels became occupied.
  size_t add(const std::vector<Eigen::Vector3f>& points);

  size_t pointsAdded() const { return points_added_; }
  size_t occupiedCount() const { return occupied_; }
  /// The hull area seen, m^2: the occupied voxels times resolution^2 (a voxel on
  /// a surface holds about resolution^2 of it).
  double coverageArea() const;
  std::vector<OccupiedVoxel> occupiedVoxels() const;
  /// The dense cloud: the mean of the points of each cloud cell.
  common::PointCloud cloud() const;

  /// Writes the occupied voxels as an OctoMap binary file (`.bt`) and the dense
  /// cloud as PLY, each atomically (a killed writer leaves the old file).
  /// Throws common::IoError.
  void writeOctomap(const std::string& path) const;
  void writeCloud(const std::string& path) const;

  /// Empties the map.
  void reset();

 private:
  struct Impl;
  InspectionMapConfig config_;
  std::unique_ptr<Impl> impl_;
  size_t points_added_ = 0;
  size_t occupied_ = 0;
};

}  // namespace sonar
}  // namespace hull_modelling
