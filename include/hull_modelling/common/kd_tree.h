#pragma once

// A nanoflann k-d tree over 3-D float points held in a std::vector (which must
// outlive the tree and not change while it is used).

#include <cstddef>
#include <vector>

#include <Eigen/Core>
#include <nanoflann.hpp>

namespace hull_modelling {
namespace common {

struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return (*points)[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using PointsKdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor>,
                                        PointsAdaptor, 3, size_t>;

}  // namespace common
}  // namespace hull_modelling
