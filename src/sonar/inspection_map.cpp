#include "hull_modelling/sonar/inspection_map.h"

#include <cmath>
#include <stdexcept>
#include <unordered_map>

#include <octomap/OcTree.h>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/cell_key.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/ply_io.h"

namespace hull_modelling {
namespace sonar {

void InspectionMapConfig::validate() const {
  if (!(resolution > 0.0) || !std::isfinite(resolution)) {
    throw std::invalid_argument("inspection map: resolution must be positive");
  }
  if (min_points < 0) throw std::invalid_argument("inspection map: min_points must be >= 0");
  if (!(cloud_resolution > 0.0) || !std::isfinite(cloud_resolution)) {
    throw std::invalid_argument("inspection map: cloud_resolution must be positive");
  }
}

int InspectionMapConfig::minPoints() const {
  if (min_points > 0) return min_points;
  return std::max(2, static_cast<int>(std::lround(resolution / 0.02)));
}

struct InspectionMap::Impl {
  explicit Impl(double resolution) : tree(resolution) {}

  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    uint32_t count = 0;
  };

  octomap::OcTree tree;
  std::unordered_map<octomap::OcTreeKey, uint32_t, octomap::OcTreeKey::KeyHash> hits;
  std::unordered_map<uint64_t, Cell> cloud;
};

InspectionMap::InspectionMap(const InspectionMapConfig& config)
    : config_((config.validate(), config)), impl_(std::make_unique<Impl>(config.resolution)) {}

InspectionMap::~InspectionMap() = default;

size_t InspectionMap::add(const std::vector<Eigen::Vector3f>& points) {
  const uint32_t needed = static_cast<uint32_t>(config_.minPoints());
  size_t new_voxels = 0;
  for (const Eigen::Vector3f& p : points) {
    if (!p.allFinite()) continue;
    octomap::OcTreeKey key;
    if (!impl_->tree.coordToKeyChecked(octomap::point3d(p.x(), p.y(), p.z()), key)) continue;
    ++points_added_;
    uint32_t& n = impl_->hits[key];
    if (++n == needed) {
      impl_->tree.setNodeValue(key, impl_->tree.getClampingThresMaxLog());
      ++occupied_;
      ++new_voxels;
    }
    Impl::Cell& c = impl_->cloud[common::cellKey(p, config_.cloud_resolution)];
    c.sum += p.cast<double>();
    ++c.count;
  }
  return new_voxels;
}

double InspectionMap::coverageArea() const {
  return static_cast<double>(occupied_) * config_.resolution * config_.resolution;
}

std::vector<OccupiedVoxel> InspectionMap::occupiedVoxels() const {
  const uint32_t needed = static_cast<uint32_t>(config_.minPoints());
  std::vector<OccupiedVoxel> out;
  out.reserve(occupied_);
  for (const auto& [key, n] : impl_->hits) {
    if (n < needed) continue;
    const octomap::point3d c = impl_->tree.keyToCoord(key);
    out.push_back(OccupiedVoxel{Eigen::Vector3f(c.x(), c.y(), c.z()), n});
  }
  return out;
}

common::PointCloud InspectionMap::cloud() const {
  common::PointCloud out;
  out.points.reserve(impl_->cloud.size());
  for (const auto& [key, c] : impl_->cloud) {
    out.push_back((c.sum / c.count).cast<float>());
  }
  return out;
}

void InspectionMap::writeOctomap(const std::string& path) const {
  common::writeFileAtomically(path, [&](std::ostream& out) {
    if (!impl_->tree.writeBinaryConst(out)) throw common::IoError("cannot write " + path);
  });
}

void InspectionMap::writeCloud(const std::string& path) const { common::writePly(path, cloud()); }

void InspectionMap::reset() {
  impl_ = std::make_unique<Impl>(config_.resolution);
  points_added_ = 0;
  occupied_ = 0;
}

}  // namespace sonar
}  // namespace hull_modelling
