#include "hull_modelling/odometry/edge_map.h"

#include <cmath>

#include "hull_modelling/common/cell_key.h"
#include "hull_modelling/common/kd_tree.h"

namespace hull_modelling {
namespace odometry {

EdgeMap::EdgeMap(double cell_size, double voxel_size)
    : cell_size_(cell_size), voxel_size_(voxel_size) {}

uint64_t EdgeMap::key(int x, int y, int z) { return common::cellKey(x, y, z); }

uint64_t EdgeMap::cellKey(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f c = p / static_cast<float>(cell_size_);
  return key(static_cast<int>(std::floor(c.x())), static_cast<int>(std::floor(c.y())),
             static_cast<int>(std::floor(c.z())));
}

uint64_t EdgeMap::voxelKey(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f v = p / static_cast<float>(voxel_size_);
  return key(static_cast<int>(std::floor(v.x())), static_cast<int>(std::floor(v.y())),
             static_cast<int>(std::floor(v.z())));
}

void EdgeMap::insert(const std::vector<Eigen::Vector3f>& points) {
  for (const Eigen::Vector3f& p : points) {
    if (!p.allFinite()) continue;
    if (cells_[cellKey(p)].voxels.emplace(voxelKey(p), MapPoint{p, 0.f}).second) ++size_;
  }
}

void EdgeMap::updateScores(const std::vector<Eigen::Vector3f>& points, const std::vector<float>& r2,
                           float rate) {
  for (size_t i = 0; i < points.size() && i < r2.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const auto cell = cells_.find(cellKey(points[i]));
    if (cell == cells_.end()) continue;
    const auto voxel = cell->second.voxels.find(voxelKey(points[i]));
    if (voxel == cell->second.voxels.end() || voxel->second.point != points[i]) continue;
    voxel->second.score += rate * (r2[i] - voxel->second.score);
  }
}

std::vector<Eigen::Vector3f> EdgeMap::extract(const Eigen::Vector3f& centre, double radius,
                                              std::vector<float>* scores) const {
  std::vector<Eigen::Vector3f> out;
  if (scores) scores->clear();
  const int reach = static_cast<int>(std::ceil(radius / cell_size_));
  const Eigen::Vector3f c = centre / static_cast<float>(cell_size_);
  const int cx = static_cast<int>(std::floor(c.x())), cy = static_cast<int>(std::floor(c.y())),
            cz = static_cast<int>(std::floor(c.z()));
  const double r2 = (radius + 0.87 * cell_size_) * (radius + 0.87 * cell_size_);
  for (int x = cx - reach; x <= cx + reach; ++x) {
    for (int y = cy - reach; y <= cy + reach; ++y) {
      for (int z = cz - reach; z <= cz + reach; ++z) {
        const Eigen::Vector3f cell_centre =
            (Eigen::Vector3f(x, y, z) + Eigen::Vector3f::Constant(0.5f)) * cell_size_;
        if ((cell_centre - centre).squaredNorm() > r2) continue;
        const auto it = cells_.find(key(x, y, z));
        if (it == cells_.end()) continue;
        for (const auto& kv : it->second.voxels) {
          out.push_back(kv.second.point);
          if (scores) scores->push_back(kv.second.score);
        }
      }
    }
  }
  return out;
}

std::vector<Eigen::Vector3f> EdgeMap::all() const {
  std::vector<Eigen::Vector3f> out;
  out.reserve(size_);
  for (const auto& cell : cells_) {
    for (const auto& kv : cell.second.voxels) out.push_back(kv.second.point);
  }
  return out;
}

void EdgeMap::clear() {
  cells_.clear();
  size_ = 0;
}

namespace {

using common::PointsAdaptor;
using KdTree = common::PointsKdTree;

}  // namespace

struct LocalMap::Tree {
  PointsAdaptor adaptor;
  KdTree index;
  explicit Tree(const std::vector<Eigen::Vector3f>* points)
      : adaptor{points}, index(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12)) {
    index.buildIndex();
  }
};

LocalMap::LocalMap(std::vector<Eigen::Vector3f> points, std::vector<float> scores)
    : points_(std::move(points)), scores_(std::move(scores)) {
  scores_.resize(points_.size(), 0.f);
  if (!points_.empty()) tree_ = std::make_unique<Tree>(&points_);
}

LocalMap::~LocalMap() = default;

size_t LocalMap::nearest(const Eigen::Vector3f& query, size_t k, size_t* indices,
                         float* sq_distances) const {
  if (!tree_) return 0;
  nanoflann::KNNResultSet<float, size_t> result(k);
  result.init(indices, sq_distances);
  tree_->index.findNeighbors(result, query.data(), nanoflann::SearchParams(32, 0.0f, false));
  return result.size();
}

}  // namespace odometry
}  // namespace hull_modelling
