#include "hull_modelling/mesh/closest_point.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

#include "embree_scene.h"

namespace hull_modelling {
namespace mesh {

// Ericson, Real-Time Collision Detection, 5.1.5.
Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double sum = va + vb + vc;
  if (!(sum > 0)) return a;  // degenerate triangle: every vertex is as close
  const double denom = 1.0 / sum;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct ClosestPointQuery::Impl {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::unique_ptr<EmbreeScene> embree;
};

namespace {

struct QueryData {
  const std::vector<Eigen::Vector3d>* vertices;
  const std::vector<Eigen::Vector3i>* triangles;
  Eigen::Vector3d point;
  ClosestPoint best;
};

bool closestCallback(RTCPointQueryFunctionArguments* args) {
  auto* data = static_cast<QueryData*>(args->userPtr);
  const Eigen::Vector3i& t = (*data->triangles)[args->primID];
  const auto& v = *data->vertices;
  const Eigen::Vector3d q = closestPointOnTriangle(data->point, v[t[0]], v[t[1]], v[t[2]]);
  const double d = (q - data->point).norm();
  if (d < data->best.distance) {
    data->best.distance = d;
    data->best.point = q;
    data->best.triangle = args->primID;
    // Embree compares in float: keep the radius from rounding below the true distance.
    args->query->radius = std::nextafter(static_cast<float>(d), std::numeric_limits<float>::max());
    return true;  // the search radius shrank
  }
  return false;
}

}  // namespace

ClosestPointQuery::ClosestPointQuery(const common::TriangleMesh& mesh)
    : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) {
    throw std::invalid_argument("closest-point query: the mesh has no triangles");
  }
  mesh.validate();
  impl_->vertices.reserve(mesh.vertices.points.size());
  for (const auto& p : mesh.vertices.points) impl_->vertices.push_back(p.cast<double>());
  impl_->triangles = mesh.triangles;

  impl_->embree = std::make_unique<EmbreeScene>(mesh, RTC_BUILD_QUALITY_MEDIUM, false);
}

ClosestPointQuery::~ClosestPointQuery() = default;

size_t ClosestPointQuery::triangleCount() const { return impl_->triangles.size(); }

ClosestPoint ClosestPointQuery::closest(const Eigen::Vector3d& p, double max_distance) const {
  QueryData data{&impl_->vertices, &impl_->triangles, p, ClosestPoint()};
  if (!p.allFinite()) return data.best;
  RTCPointQuery query;
  query.x = static_cast<float>(p.x());
  query.y = static_cast<float>(p.y());
  query.z = static_cast<float>(p.z());
  query.radius = std::isfinite(max_distance) ? std::nextafter(static_cast<float>(max_distance),
                                                              std::numeric_limits<float>::max())
                                             : std::numeric_limits<float>::infinity();
  query.time = 0.f;
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->embree->scene, &query, &context, closestCallback, &data);
  if (data.best.distance > max_distance) data.best = ClosestPoint();
  return data.best;
}

std::vector<double> ClosestPointQuery::distances(const std::vector<Eigen::Vector3f>& points,
                                                 double max_distance, int threads) const {
  std::vector<double> out(points.size(), std::numeric_limits<double>::infinity());
  unsigned n_threads = threads > 0 ? static_cast<unsigned>(threads)
                                   : std::max(1u, std::thread::hardware_concurrency());
  n_threads =
      static_cast<unsigned>(std::min<size_t>(n_threads, std::max<size_t>(1, points.size() / 1024)));
  std::atomic<size_t> next{0};
  constexpr size_t kChunk = 4096;
  auto work = [&]() {
    for (size_t begin; (begin = next.fetch_add(kChunk)) < points.size();) {
      const size_t end = std::min(points.size(), begin + kChunk);
      for (size_t i = begin; i < end; ++i) {
        out[i] = closest(points[i].cast<double>(), max_distance).distance;
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace mesh
}  // namespace hull_modelling
