#pragma once

// One 64-bit key per cell of a regular grid, for hash maps of sparse cells:
// 21 bits per axis, offset so that negative indices stay distinct (indices in
// [-2^20, 2^20), +-100 km at 0.1 m cells).

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

namespace hull_modelling {
namespace common {

inline uint64_t cellKey(int x, int y, int z) {
  const uint64_t m = (uint64_t(1) << 21) - 1;
  return ((static_cast<uint64_t>(x + (1 << 20)) & m) << 42) |
         ((static_cast<uint64_t>(y + (1 << 20)) & m) << 21) |
         (static_cast<uint64_t>(z + (1 << 20)) & m);
}

inline uint64_t cellKey(const Eigen::Vector3i& c) { return cellKey(c.x(), c.y(), c.z()); }

/// The key of the cell of side `cell` that holds p.
inline uint64_t cellKey(const Eigen::Vector3f& p, double cell) {
  return cellKey(static_cast<int>(std::floor(p.x() / cell)),
                 static_cast<int>(std::floor(p.y() / cell)),
                 static_cast<int>(std::floor(p.z() / cell)));
}

}  // namespace common
}  // namespace hull_modelling
