#include "hull_modelling/mesh/align.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include <Eigen/Cholesky>

namespace hull_modelling {
namespace mesh {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

RobustKernel parseRobustKernel(const std::string& name) {
  if (name == "cauchy") return RobustKernel::kCauchy;
  if (name == "huber") return RobustKernel::kHuber;
  throw std::invalid_argument("unknown robust kernel '" + name + "' (expected cauchy or huber)");
}

void validateConfig(const AlignConfig& c) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("alignment: ") + name + " must be positive");
    }
  };
  for (double v : c.voxel_sizes) positive(v, "every voxel size");
  if (c.max_points < 10) throw std::invalid_argument("alignment: max_points must be at least 10");
  if (c.max_iterations < 1) {
    throw std::invalid_argument("alignment: max_iterations must be at least 1");
  }
  positive(c.correspondence_factor, "correspondence_factor");
  positive(c.kernel_factor, "kernel_factor");
  positive(c.min_correspondence_distance, "min_correspondence_distance");
  if (!(c.max_correspondence_distance >= 0.0)) {
    throw std::invalid_argument("alignment: max_correspondence_distance must be >= 0");
  }
  if (!(c.coarse_trigger_fraction >= 0.0 && c.coarse_trigger_fraction <= 1.0)) {
    throw std::invalid_argument("alignment: coarse_trigger_fraction must be in [0, 1]");
  }
  if (c.coarse_yaw_steps < 1) {
    throw std::invalid_argument("alignment: coarse_yaw_steps must be at least 1");
  }
}

Eigen::Vector3d rollPitchYaw(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return Eigen::Vector3d(std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0)));
}

Eigen::Matrix3d fromRollPitchYaw(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

namespace {

unsigned threadCount(int threads, size_t n) {
  const unsigned t = threads > 0 ? static_cast<unsigned>(threads)
                                 : std::max(1u, std::thread::hardware_concurrency());
  return static_cast<unsigned>(std::min<size_t>(t, std::max<size_t>(1, n / 256)));
}

/// Calls f(thread, begin, end) on `threads` consecutive parts of [0, n).
template <typename F>
void parallelParts(size_t n, unsigned threads, const F& f) {
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) {
    pool.emplace_back([&f, n, threads, t] { f(t, n * t / threads, n * (t + 1) / threads); });
  }
  f(0u, 0, n / threads);
  for (auto& t : pool) t.join();
}

/// At most `count` finite points spread over the cloud (one random point per stride).
std::vector<Eigen::Vector3f> spreadSample(const std::vector<Eigen::Vector3f>& points, size_t count,
                                          std::mt19937& rng) {
  std::vector<Eigen::Vector3f> finite;
  if (points.size() <= count) {
    for (const auto& p : points) {
      if (p.allFinite()) finite.push_back(p);
    }
    return finite;
  }
  const double stride = static_cast<double>(points.size()) / static_cast<double>(count);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  finite.reserve(count);
  for (size_t k = 0; k < count; ++k) {
    const size_t i = std::min(points.size() - 1,
                              static_cast<size_t>((static_cast<double>(k) + u(rng)) * stride));
    if (points[i].allFinite()) finite.push_back(points[i]);
  }
  return finite;
}

/// One point per occupied voxel (the first seen), then at most max_points of them.
std::vector<Eigen::Vector3d> voxelSample(const std::vector<Eigen::Vector3f>& pool, double voxel,
                                         size_t max_points, std::mt19937& rng) {
  std::vector<Eigen::Vector3d> out;
  std::unordered_map<uint64_t, size_t> seen;
  seen.reserve(pool.size());
  const double inv = 1.0 / voxel;
  for (const auto& p : pool) {
    const Eigen::Vector3d q = p.cast<double>() * inv;
    const uint64_t x = static_cast<uint64_t>(static_cast<int64_t>(std::floor(q.x())) & 0x1fffff);
    const uint64_t y = static_cast<uint64_t>(static_cast<int64_t>(std::floor(q.y())) & 0x1fffff);
    const uint64_t z = static_cast<uint64_t>(static_cast<int64_t>(std::floor(q.z())) & 0x1fffff);
    if (seen.emplace((x << 42) | (y << 21) | z, out.size()).second) {
      out.push_back(p.cast<double>());
    }
  }
  if (out.size() > max_points) {
    for (size_t i = 0; i < max_points; ++i) {
      std::uniform_int_distribution<size_t> pick(i, out.size() - 1);
      std::swap(out[i], out[pick(rng)]);
    }
    out.resize(max_points);
  }
  return out;
}

struct Accumulator {
  Matrix6d h = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double sum_squared = 0.0;
  size_t inliers = 0;
};

class Registration {
 public:
  Registration(const common::TriangleMesh& mesh, const ClosestPointQuery& query,
               const AlignConfig& config)
      : query_(query), config_(config) {
    normals_.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3d a = mesh.vertices.points[t[0]].cast<double>();
      const Eigen::Vector3d b = mesh.vertices.points[t[1]].cast<double>();
      const Eigen::Vector3d c = mesh.vertices.points[t[2]].cast<double>();
      const Eigen::Vector3d n = (b - a).cross(c - a);
      const double norm = n.norm();
      normals_.push_back(norm > 0.0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::Zero());
    }
  }

  /// Correspondences of every point at `t`; with `linearise`, the normal equations too.
  Accumulator evaluate(const std::vector<Eigen::Vector3d>& points, const Eigen::Isometry3d& t,
                       double max_distance, double kernel_scale, bool linearise) const {
    const unsigned threads = threadCount(config_.threads, points.size());
    std::vector<Accumulator> parts(threads);
    parallelParts(points.size(), threads, [&](unsigned k, size_t begin, size_t end) {
      Accumulator& a = parts[k];
      for (size_t i = begin; i < end; ++i) {
        const Eigen::Vector3d x = t * points[i];
        const ClosestPoint cp = query_.closest(x, max_distance);
        if (!cp.found()) continue;
        ++a.inliers;
        a.sum_squared += cp.distance * cp.distance;
        if (!linearise) continue;
        const Eigen::Vector3d& n = normals_[cp.triangle];
        if (n.isZero()) continue;
        const double r = n.dot(x - cp.point);
        const double w = weight(r, kernel_scale);
        Vector6d j;
        j << x.cross(n), n;
        a.h.selfadjointView<Eigen::Lower>().rankUpdate(j, w);
        a.g += (w * r) * j;
      }
    });
    Accumulator sum;
    for (const Accumulator& a : parts) {
      sum.h += a.h.selfadjointView<Eigen::Lower>();
      sum.g += a.g;
      sum.sum_squared += a.sum_squared;
      sum.inliers += a.inliers;
    }
    return sum;
  }

  struct LevelResult {
    int iterations = 0;
    bool converged = false;
  };

  /// Gauss-Newton on the weighted point-to-plane residuals, updating `t`.
  LevelResult run(const std::vector<Eigen::Vector3d>& points, Eigen::Isometry3d* t,
                  double max_distance, double kernel_scale, int max_iterations,
                  const std::function<void()>& on_iteration) const {
    LevelResult result;
    for (int it = 0; it < max_iterations; ++it) {
      const Accumulator a = evaluate(points, *t, max_distance, kernel_scale, true);
      ++result.iterations;
      if (on_iteration) on_iteration();
      if (a.inliers < 6) break;
      const double damping = 1e-9 * std::max(1.0, a.h.trace());
      const Vector6d delta = (a.h + damping * Matrix6d::Identity()).ldlt().solve(-a.g);
      if (!delta.allFinite()) break;
      const Eigen::Vector3d omega = delta.head<3>();
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      const double angle = omega.norm();
      if (angle > 0.0) step.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
      step.translation() = delta.tail<3>();
      *t = step * *t;
      if (delta.tail<3>().norm() < config_.convergence_translation &&
          angle < config_.convergence_rotation) {
        result.converged = true;
        break;
      }
    }
    return result;
  }

 private:
  double weight(double r, double c) const {
    const double a = std::abs(r);
    if (config_.kernel == RobustKernel::kHuber) return a <= c ? 1.0 : c / a;
    return 1.0 / (1.0 + (r / c) * (r / c));
  }

  const ClosestPointQuery& query_;
  const AlignConfig& config_;
  std::vector<Eigen::Vector3d> normals_;
};

}  // namespace

AlignResult alignToMesh(const std::vector<Eigen::Vector3f>& points,
                        const common::TriangleMesh& mesh, const ClosestPointQuery& query,
                        const Eigen::Isometry3d& initial, const AlignConfig& config,
                        const std::function<void(size_t, size_t)>& progress) {
  validateConfig(config);
  if (query.triangleCount() != mesh.triangles.size()) {
    throw std::invalid_argument("alignment: the closest-point query was built on another mesh");
  }
  std::mt19937 rng(config.seed);
  const std::vector<Eigen::Vector3f> pool =
      spreadSample(points, std::max<size_t>(200000, 10 * config.max_points), rng);
  if (pool.empty()) throw std::invalid_argument("alignment: the cloud has no finite points");

  // Model size and area-weighted centroid.
  Eigen::AlignedBox3d box;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double area = 0.0;
  for (const auto& p : mesh.vertices.points) box.extend(p.cast<double>());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices.points[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices.points[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices.points[t[2]].cast<double>();
    const double w = 0.5 * (b - a).cross(c - a).norm();
    centroid += w * (a + b + c) / 3.0;
    area += w;
  }
  centroid = area > 0.0 ? Eigen::Vector3d(centroid / area) : box.center();
  const double diagonal = std::max(box.diagonal().norm(), 1e-3);

  std::vector<double> voxels = config.voxel_sizes;
  if (voxels.empty()) voxels = {diagonal / 100.0, diagonal / 300.0, diagonal / 1000.0};
  auto correspondence = [&](double voxel, bool finest) {
    double d = config.correspondence_factor * voxel;
    if (finest) d = std::max(d, config.min_correspondence_distance);
    if (config.max_correspondence_distance > 0.0)
      d = std::min(d, config.max_correspondence_distance);
    return d;
  };
  auto kernel = [&](double voxel) { return std::max(0.01, config.kernel_factor * voxel); };

  const size_t coarse_iterations = 15;
  const size_t total_iterations =
      voxels.size() * static_cast<size_t>(config.max_iterations) +
      (config.coarse ? coarse_iterations * static_cast<size_t>(config.coarse_yaw_steps) : 0);
  size_t done_iterations = 0;
  const std::function<void()> tick = [&]() {
    ++done_iterations;
    if (progress) progress(std::min(done_iterations, total_iterations), total_iterations);
  };

  Registration registration(mesh, query, config);
  AlignResult result;
  Eigen::Isometry3d t = initial;

  // Coarse step.
  const std::vector<Eigen::Vector3d> coarse_sample =
      voxelSample(pool, voxels.front(), std::min<size_t>(config.max_points, 5000), rng);
  const double coarse_distance = correspondence(voxels.front(), voxels.size() == 1);
  auto fraction = [&](const Eigen::Isometry3d& pose, double distance) {
    const Accumulator a = registration.evaluate(coarse_sample, pose, distance, 1.0, false);
    return static_cast<double>(a.inliers) / static_cast<double>(coarse_sample.size());
  };
  result.initial_fraction = fraction(t, coarse_distance);
  if (config.coarse && result.initial_fraction < config.coarse_trigger_fraction) {
    result.coarse_used = true;
    Eigen::Vector3d cloud_centroid = Eigen::Vector3d::Zero();
    for (const auto& p : coarse_sample) cloud_centroid += t * p;
    cloud_centroid /= static_cast<double>(coarse_sample.size());
    // Wide correspondences for the candidates: the centroids of a partial view
    // and of the whole model can be far apart.
    const double wide = std::max(coarse_distance, diagonal / 5.0);
    // Candidates are scored by the points within one coarse voxel of the mesh:
    // tight enough to tell a hull from its mirror image.
    const double score_distance = voxels.front();
    Eigen::Isometry3d best = t;
    double best_score = fraction(t, score_distance);
    for (int k = 0; k < config.coarse_yaw_steps; ++k) {
      const double yaw = 2.0 * M_PI * k / config.coarse_yaw_steps;
      Eigen::Isometry3d candidate = Eigen::Translation3d(centroid) *
                                    Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                    Eigen::Translation3d(-cloud_centroid) * t;
      registration.run(coarse_sample, &candidate, wide, wide / 4.0,
                       static_cast<int>(coarse_iterations) / 3, tick);
      registration.run(
          coarse_sample, &candidate, coarse_distance, kernel(voxels.front()),
          static_cast<int>(coarse_iterations) - static_cast<int>(coarse_iterations) / 3, tick);
      const double score = fraction(candidate, score_distance);
      // Ties go to the earlier candidate: the given orientation first.
      if (score > best_score + 0.02) {
        best_score = score;
        best = candidate;
      }
    }
    t = best;
  }
  result.start = t;

  // Coarse to fine.
  for (size_t level = 0; level < voxels.size(); ++level) {
    const bool finest = level + 1 == voxels.size();
    const std::vector<Eigen::Vector3d> sample =
        level == 0 && config.max_points <= 5000
            ? coarse_sample
            : voxelSample(pool, voxels[level], config.max_points, rng);
    const double max_distance = correspondence(voxels[level], finest);
    const Registration::LevelResult r = registration.run(
        sample, &t, max_distance, kernel(voxels[level]), config.max_iterations, tick);
    result.iterations += r.iterations;
    if (finest) {
      result.converged = r.converged;
      const Accumulator a = registration.evaluate(sample, t, max_distance, 1.0, false);
      result.points_used = sample.size();
      result.inlier_fraction =
          sample.empty() ? 0.0
                         : static_cast<double>(a.inliers) / static_cast<double>(sample.size());
      result.rms = a.inliers ? std::sqrt(a.sum_squared / static_cast<double>(a.inliers)) : 0.0;
    }
  }
  if (progress) progress(total_iterations, total_iterations);
  result.transform = t;
  return result;
}

}  // namespace mesh
}  // namespace hull_modelling
