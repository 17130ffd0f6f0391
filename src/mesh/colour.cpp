#include "hull_modelling/mesh/colour.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "hull_modelling/common/cloud_io.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/kd_tree.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/mesh/closest_point.h"
#include "refine_parallel.h"

namespace hull_modelling {
namespace mesh {

namespace {

// viridis at t = 0, 1/8, ..., 1 (matplotlib), interpolated linearly.
constexpr std::array<std::array<uint8_t, 3>, 9> kViridis{{{68, 1, 84},
                                                          {71, 44, 122},
                                                          {59, 81, 139},
                                                          {44, 113, 142},
                                                          {33, 144, 141},
                                                          {39, 173, 129},
                                                          {92, 200, 99},
                                                          {170, 220, 50},
                                                          {253, 231, 37}}};

uint8_t toByte(double v) {
  return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
}

// Turbo, the polynomial approximation published with the colour map.
common::Rgb turbo(double x) {
  const double x2 = x * x, x3 = x2 * x, x4 = x2 * x2, x5 = x4 * x;
  const double r = 0.13572138 + 4.61539260 * x - 42.66032258 * x2 + 132.13108234 * x3 -
                   152.94239396 * x4 + 59.28637943 * x5;
  const double g = 0.09140261 + 2.19418839 * x + 4.84296658 * x2 - 14.18503333 * x3 +
                   4.27729857 * x4 + 2.82956604 * x5;
  const double b = 0.10667330 + 12.64194608 * x - 60.58204836 * x2 + 110.36276771 * x3 -
                   89.90310912 * x4 + 27.34824973 * x5;
  return common::Rgb{toByte(r), toByte(g), toByte(b)};
}

using CloudAdaptor = common::PointsAdaptor;
using CloudTree = common::PointsKdTree;

}  // namespace

ColourMap parseColourMap(const std::string& name) {
  if (name == "viridis") return ColourMap::kViridis;
  if (name == "turbo") return ColourMap::kTurbo;
  if (name == "grey" || name == "gray") return ColourMap::kGrey;
  throw std::invalid_argument("unknown colour map '" + name +
                              "' (expected viridis, turbo or grey)");
}

std::string toString(ColourMap map) {
  switch (map) {
    case ColourMap::kViridis:
      return "viridis";
    case ColourMap::kTurbo:
      return "turbo";
    case ColourMap::kGrey:
      return "grey";
  }
  return "?";
}

common::Rgb colourMap(ColourMap map, double t) {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  switch (map) {
    case ColourMap::kTurbo:
      return turbo(t);
    case ColourMap::kGrey: {
      const uint8_t v = toByte(t);
      return common::Rgb{v, v, v};
    }
    case ColourMap::kViridis:
      break;
  }
  const double s = t * (kViridis.size() - 1);
  const size_t i = std::min(static_cast<size_t>(s), kViridis.size() - 2);
  const double f = s - static_cast<double>(i);
  common::Rgb c;
  uint8_t* out[3] = {&c.r, &c.g, &c.b};
  for (int k = 0; k < 3; ++k) {
    *out[k] =
        static_cast<uint8_t>(std::lround((1.0 - f) * kViridis[i][k] + f * kViridis[i + 1][k]));
  }
  return c;
}

struct DistanceReference::Impl {
  std::unique_ptr<ClosestPointQuery> mesh;
  std::vector<Eigen::Vector3f> points;
  CloudAdaptor adaptor{&points};
  std::unique_ptr<CloudTree> tree;
};

DistanceReference::DistanceReference(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DistanceReference::DistanceReference(DistanceReference&&) noexcept = default;
DistanceReference& DistanceReference::operator=(DistanceReference&&) noexcept = default;
DistanceReference::~DistanceReference() = default;

DistanceReference DistanceReference::fromMesh(const common::TriangleMesh& mesh) {
  auto impl = std::make_unique<Impl>();
  impl->mesh = std::make_unique<ClosestPointQuery>(mesh);
  return DistanceReference(std::move(impl));
}

DistanceReference DistanceReference::fromCloud(const common::PointCloud& cloud) {
  auto impl = std::make_unique<Impl>();
  impl->points.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.isValid(i)) impl->points.push_back(cloud.points[i]);
  }
  if (impl->points.empty()) {
    throw std::invalid_argument("the reference cloud has no valid points");
  }
  impl->adaptor.points = &impl->points;
  impl->tree =
      std::make_unique<CloudTree>(3, impl->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  impl->tree->buildIndex();
  return DistanceReference(std::move(impl));
}

DistanceReference DistanceReference::load(const std::string& path) {
  const std::string ext = common::fileExtension(path);
  if (ext == ".ply") {
    common::TriangleMesh mesh = common::readPly(path);
    try {
      if (!mesh.triangles.empty()) return fromMesh(mesh);
      return fromCloud(mesh.vertices);
    } catch (const std::invalid_argument& e) {
      throw common::FormatError(path + ": " + e.what());
    }
  }
  if (ext == ".pcd") {
    const common::PointCloud cloud = common::readCloud(path);
    try {
      return fromCloud(cloud);
    } catch (const std::invalid_argument& e) {
      throw common::FormatError(path + ": " + e.what());
    }
  }
  throw common::FormatError(path + ": unknown reference format '" + ext +
                            "' (expected .ply or .pcd)");
}

bool DistanceReference::isMesh() const { return impl_->mesh != nullptr; }

std::vector<double> DistanceReference::distances(const std::vector<Eigen::Vector3f>& points) const {
  if (impl_->mesh) return impl_->mesh->distances(points);
  std::vector<double> out(points.size(), std::numeric_limits<double>::infinity());
  const CloudTree& tree = *impl_->tree;
  parallelRanges(points.size(), [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      if (!points[i].allFinite()) continue;
      size_t index = 0;
      float sq = 0.0f;
      nanoflann::KNNResultSet<float, size_t> result(1);
      result.init(&index, &sq);
      tree.findNeighbors(result, points[i].data(), nanoflann::SearchParams(32, 0.0f, false));
      out[i] = std::sqrt(static_cast<double>(sq));
    }
  });
  return out;
}

}  // namespace mesh
}  // namespace hull_modelling
