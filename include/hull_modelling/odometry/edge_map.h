#pragma once

// The unoptimised global map of feature points: a hash of coarse cells, each
// voxel-filtered, from which the local map around the robot is extracted.

#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace hull_modelling {
namespace odometry {

class EdgeMap {
 public:
  EdgeMap(double cell_size, double voxel_size);

  /// Adds points (in the map frame); a voxel already holding a point keeps it.
  void insert(const std::vector<Eigen::Vector3f>& points);
  /// The points of every cell whose centre is within `radius` of `centre`.
  std::vector<Eigen::Vector3f> extract(const Eigen::Vector3f& centre, double radius) const;
  std::vector<Eigen::Vector3f> all() const;
  size_t size() const { return size_; }
  size_t cells() const { return cells_.size(); }
  void clear();

 private:
  struct Cell {
    std::unordered_map<uint64_t, Eigen::Vector3f> voxels;
  };
  static uint64_t key(int x, int y, int z);
  double cell_size_, voxel_size_;
  std::unordered_map<uint64_t, Cell> cells_;
  size_t size_ = 0;
};

/// A local map with a k-d tree for nearest-neighbour queries.
class LocalMap {
 public:
  explicit LocalMap(std::vector<Eigen::Vector3f> points);
  ~LocalMap();
  LocalMap(const LocalMap&) = delete;
  LocalMap& operator=(const LocalMap&) = delete;

  /// Up to k nearest points (indices into points()) and their squared distances.
  size_t nearest(const Eigen::Vector3f& query, size_t k, size_t* indices,
                 float* sq_distances) const;
  const std::vector<Eigen::Vector3f>& points() const { return points_; }
  size_t size() const { return points_.size(); }

 private:
  struct Tree;
  std::vector<Eigen::Vector3f> points_;
  std::unique_ptr<Tree> tree_;
};

}  // namespace odometry
}  // namespace hull_modelling
