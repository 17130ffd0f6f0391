#pragma once

// The unoptimised global map of feature points: a hash of coarse cells, each
// voxel-filtered, from which the local map around the robot is extracted. Each
// point carries a score: the running mean square of the registration residuals
// it took part in (m^2), low for points that agree with the rest of the map.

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

  /// Adds points (in the map frame) with a score of 0; a voxel already holding a
  /// point keeps it.
  void insert(const std::vector<Eigen::Vector3f>& points);
  /// Moves the score of each map point (given exactly as stored) towards the
  /// squared residual beside it by `rate`: s += rate * (r2 - s). Points no longer
  /// in the map are ignored.
  void updateScores(const std::vector<Eigen::Vector3f>& points, const std::vector<float>& r2,
                    float rate);
  /// The points of every cell whose centre is within `radius` of `centre`, and
  /// their scores when `scores` is given.
  std::vector<Eigen::Vector3f> extract(const Eigen::Vector3f& centre, double radius,
                                       std::vector<float>* scores = nullptr) const;
  std::vector<Eigen::Vector3f> all() const;
  size_t size() const { return size_; }
  size_t cells() const { return cells_.size(); }
  void clear();

 private:
  struct MapPoint {
    Eigen::Vector3f point;
    float score;
  };
  struct Cell {
    std::unordered_map<uint64_t, MapPoint> voxels;
  };
  static uint64_t key(int x, int y, int z);
  uint64_t cellKey(const Eigen::Vector3f& p) const;
  uint64_t voxelKey(const Eigen::Vector3f& p) const;
  double cell_size_, voxel_size_;
  std::unordered_map<uint64_t, Cell> cells_;
  size_t size_ = 0;
};

/// A local map with a k-d tree for nearest-neighbour queries, and the scores of
/// its points (all 0 when none are given).
class LocalMap {
 public:
  explicit LocalMap(std::vector<Eigen::Vector3f> points, std::vector<float> scores = {});
  ~LocalMap();
  LocalMap(const LocalMap&) = delete;
  LocalMap& operator=(const LocalMap&) = delete;

  /// Up to k nearest points (indices into points()) and their squared distances.
  size_t nearest(const Eigen::Vector3f& query, size_t k, size_t* indices,
                 float* sq_distances) const;
  const std::vector<Eigen::Vector3f>& points() const { return points_; }
  const std::vector<float>& scores() const { return scores_; }
  /// The scores change as the odometry registers sweeps; the points never do.
  std::vector<float>& scores() { return scores_; }
  size_t size() const { return points_.size(); }

 private:
  struct Tree;
  std::vector<Eigen::Vector3f> points_;
  std::vector<float> scores_;
  std::unique_ptr<Tree> tree_;
};

}  // namespace odometry
}  // namespace hull_modelling
