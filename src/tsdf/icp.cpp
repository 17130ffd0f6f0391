#include "hull_modelling/tsdf/icp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <Eigen/Eigenvalues>

namespace hull_modelling {
namespace tsdf {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// Observed corners needed for a distance sample.
constexpr int kMinCorners = 5;

/// Sums of one evaluation of the residuals at a pose.
struct Accumulator {
  Matrix6d h = Matrix6d::Zero();  ///< J^T W J, rotation scaled by the lever length
  Vector6d b = Vector6d::Zero();  ///< J^T W r
  double weight = 0.0;            ///< sum of the robust weights
  double cost = 0.0;              ///< sum of min(r, max)^2, unmatched at max
  double robust = 0.0;            ///< sum of the Cauchy costs, unmatched at max
  size_t matched = 0;

  void add(const Accumulator& o) {
    h += o.h;
    b += o.b;
    weight += o.weight;
    cost += o.cost;
    robust += o.robust;
    matched += o.matched;
  }
};

/// The eigen-directions of the normalised Hessian that reach the observability.
struct Observed {
  Eigen::SelfAdjointEigenSolver<Matrix6d> eigen;
  std::array<bool, 6> observed{};
  int count = 0;
};

Observed observedDirections(const Accumulator& a, double min_observability) {
  Observed o;
  if (!(a.weight > 0.0)) return o;
  o.eigen.compute(a.h / a.weight);
  for (int k = 0; k < 6; ++k) {
    o.observed[k] = o.eigen.eigenvalues()[k] >= min_observability;
    o.count += o.observed[k];
  }
  return o;
}

/// Angle of a rotation, rad.
double rotationAngle(const Eigen::Matrix3d& r) { return Eigen::AngleAxisd(r).angle(); }

}  // namespace

std::optional<DistanceSample> sampleDistance(const TsdfLayer& layer, const Eigen::Vector3f& p,
                                             float min_weight) {
  const float vs = layer.voxelSize();
  const Eigen::Vector3f u = p / vs - Eigen::Vector3f::Constant(0.5f);
  const Eigen::Vector3f fl(std::floor(u.x()), std::floor(u.y()), std::floor(u.z()));
  if (!fl.allFinite() || fl.cwiseAbs().maxCoeff() > 1e9f) return std::nullopt;
  const Index3 g0 = fl.cast<int>();
  const Eigen::Vector3f f = u - fl;
  const int n = layer.voxelsPerSide();
  const Index3 b = layer.blockIndexOfGlobal(g0);
  const Index3 l = g0 - b * n;
  // Corner c has the offsets (c & 1, c >> 1 & 1, c >> 2 & 1).
  float d[8];
  bool valid[8];
  int count = 0;
  if (l.x() < n - 1 && l.y() < n - 1 && l.z() < n - 1) {
    // All 8 in one block: one look-up.
    const Block* blk = layer.block(b);
    if (blk == nullptr) return std::nullopt;
    const std::vector<TsdfVoxel>& voxels = blk->voxels();
    const size_t base = blk->linear(l);
    const size_t sy = static_cast<size_t>(n), sz = static_cast<size_t>(n) * n;
    for (int c = 0; c < 8; ++c) {
      const TsdfVoxel& v = voxels[base + (c & 1) + ((c >> 1) & 1) * sy + ((c >> 2) & 1) * sz];
      valid[c] = v.weight > 0.0f && v.weight >= min_weight;
      d[c] = v.distance;
      count += valid[c];
    }
  } else {
    for (int c = 0; c < 8; ++c) {
      const TsdfVoxel* v = layer.voxel(g0 + Index3(c & 1, (c >> 1) & 1, (c >> 2) & 1));
      valid[c] = v != nullptr && v->weight > 0.0f && v->weight >= min_weight;
      d[c] = valid[c] ? v->distance : 0.0f;
      count += valid[c];
    }
  }
  if (count < kMinCorners) return std::nullopt;
  if (count < 8) {
    // Least-squares plane through the observed corners (cube units).
    Eigen::Vector3f mean_o = Eigen::Vector3f::Zero();
    float mean_d = 0.0f;
    for (int c = 0; c < 8; ++c) {
      if (!valid[c]) continue;
      mean_o += Eigen::Vector3f(c & 1, (c >> 1) & 1, (c >> 2) & 1);
      mean_d += d[c];
    }
    mean_o /= static_cast<float>(count);
    mean_d /= static_cast<float>(count);
    Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
    Eigen::Vector3f cross = Eigen::Vector3f::Zero();
    for (int c = 0; c < 8; ++c) {
      if (!valid[c]) continue;
      const Eigen::Vector3f o = Eigen::Vector3f(c & 1, (c >> 1) & 1, (c >> 2) & 1) - mean_o;
      cov += o * o.transpose();
      cross += o * (d[c] - mean_d);
    }
    // Corners in one plane leave the gradient across it open.
    if (!(cov.determinant() > 0.1f)) return std::nullopt;
    const Eigen::Vector3f g = cov.inverse() * cross;
    DistanceSample s;
    s.distance = mean_d + g.dot(f - mean_o);
    s.gradient = g / vs;
    return s;
  }
  const float fx = f.x(), fy = f.y(), fz = f.z();
  const float gx = 1.0f - fx, gy = 1.0f - fy, gz = 1.0f - fz;
  // Along x first, then y, then z.
  const float d00 = gx * d[0] + fx * d[1];  // y0 z0
  const float d10 = gx * d[2] + fx * d[3];  // y1 z0
  const float d01 = gx * d[4] + fx * d[5];  // y0 z1
  const float d11 = gx * d[6] + fx * d[7];  // y1 z1
  const float d0 = gy * d00 + fy * d10;     // z0
  const float d1 = gy * d01 + fy * d11;     // z1
  DistanceSample s;
  s.distance = gz * d0 + fz * d1;
  const float dx = gy * gz * (d[1] - d[0]) + fy * gz * (d[3] - d[2]) + gy * fz * (d[5] - d[4]) +
                   fy * fz * (d[7] - d[6]);
  const float dy = gz * (d10 - d00) + fz * (d11 - d01);
  const float dz = d1 - d0;
  s.gradient = Eigen::Vector3f(dx, dy, dz) / vs;
  return s;
}

const char* statusName(TsdfIcpResult::Status status) {
  using S = TsdfIcpResult::Status;
  switch (status) {
    case S::kAccepted:
      return "accepted";
    case S::kTooFewPoints:
      return "too few points";
    case S::kTooFewInliers:
      return "too few inliers";
    case S::kDegenerate:
      return "degenerate";
    case S::kStepTooLarge:
      return "step too large";
    case S::kNotImproved:
      return "not improved";
  }
  return "unknown";
}

TsdfIcp::TsdfIcp(const TsdfLayer& layer, const TsdfIcpConfig& config)
    : layer_(layer), config_(config) {
  const TsdfIcpConfig& c = config_;
  if (c.min_map_sweeps < 0 || c.iterations < 1 || c.max_points < 1 || !(c.min_range >= 0.0f) ||
      !(c.max_range > c.min_range) || !(c.min_weight >= 0.0f) ||
      !(c.max_correspondence_distance > 0.0f) || !(c.robust_scale > 0.0f) || c.min_points < 1 ||
      !(c.min_inlier_fraction >= 0.0 && c.min_inlier_fraction <= 1.0) ||
      !(c.min_observability > 0.0) || c.min_constrained_directions < 0 ||
      c.min_constrained_directions > 6 || !(c.max_translation_step > 0.0) ||
      !(c.max_rotation_step > 0.0) || !(c.convergence_translation >= 0.0) ||
      !(c.convergence_rotation >= 0.0) || c.threads < 1) {
    throw std::invalid_argument(
        "TSDF ICP: min_map_sweeps >= 0, iterations, max_points, min_points and threads must be >= "
        "1, "
        "0 <= min_range < max_range, min_weight >= 0, max_correspondence_distance, "
        "robust_scale, min_observability and the step limits positive, "
        "min_inlier_fraction in [0, 1], min_constrained_directions in [0, 6]");
  }
}

TsdfIcpResult TsdfIcp::align(const common::PointCloud& sweep,
                             const Eigen::Isometry3d& world_T_sensor) const {
  std::vector<Eigen::Vector3f> points;
  points.reserve(sweep.size());
  for (size_t i = 0; i < sweep.size(); ++i) {
    if (sweep.isValid(i)) points.push_back(sweep.points[i]);
  }
  return align(points, world_T_sensor);
}

TsdfIcpResult TsdfIcp::align(const std::vector<Eigen::Vector3f>& points_sensor,
                             const Eigen::Isometry3d& world_T_sensor) const {
  const auto t0 = std::chrono::steady_clock::now();
  if (!world_T_sensor.matrix().allFinite()) {
    throw std::invalid_argument("TSDF ICP: the initial pose is not finite");
  }
  using Status = TsdfIcpResult::Status;
  const TsdfIcpConfig& c = config_;
  TsdfIcpResult result;
  result.pose = result.solution = world_T_sensor;
  auto finish = [&](Status status, const std::string& reason) {
    result.status = status;
    result.accepted = status == Status::kAccepted;
    result.reason = reason;
    result.pose = result.accepted ? result.solution : world_T_sensor;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  };

  // Usable points, then every k-th of them.
  std::vector<Eigen::Vector3f> usable;
  usable.reserve(points_sensor.size());
  const float min_sq = c.min_range * c.min_range, max_sq = c.max_range * c.max_range;
  for (const Eigen::Vector3f& p : points_sensor) {
    if (!p.allFinite()) continue;
    const float sq = p.squaredNorm();
    if (sq >= min_sq && sq <= max_sq && sq > 0.0f) usable.push_back(p);
  }
  const size_t stride =
      std::max<size_t>(1, (usable.size() + c.max_points - 1) / static_cast<size_t>(c.max_points));
  std::vector<Eigen::Vector3f> points;
  points.reserve(usable.size() / stride + 1);
  for (size_t i = 0; i < usable.size(); i += stride) points.push_back(usable[i]);
  result.points = points.size();
  const size_t min_points = static_cast<size_t>(c.min_points);
  if (points.size() < min_points) {
    return finish(
        Status::kTooFewPoints,
        std::to_string(points.size()) + " usable points, fewer than " + std::to_string(min_points));
  }

  // Rotations act about the centroid of the points (world frame at the initial
  // pose) and are scaled by their RMS distance from it.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) centre += world_T_sensor * p.cast<double>();
  centre /= static_cast<double>(points.size());
  double lever = 0.0;
  for (const Eigen::Vector3f& p : points) {
    lever += (world_T_sensor * p.cast<double>() - centre).squaredNorm();
  }
  lever = std::max(1e-3, std::sqrt(lever / points.size()));

  const float max_r = c.max_correspondence_distance;
  const double max_r2 = static_cast<double>(max_r) * max_r;
  const float inv_scale2 = 1.0f / (c.robust_scale * c.robust_scale);
  // Cauchy cost 0.5 s^2 log(1 + r^2 / s^2); an unmatched point costs as one at max_r.
  const double half_scale2 = 0.5 * c.robust_scale * c.robust_scale;
  const double max_robust = half_scale2 * std::log1p(max_r2 * inv_scale2);
  const float min_weight = c.min_weight;
  const Eigen::Vector3f centre_f = centre.cast<float>();
  const float inv_lever = static_cast<float>(1.0 / lever);

  auto evaluateRange = [&](const Eigen::Isometry3f& t, size_t begin, size_t end, Accumulator* acc) {
    for (size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f q = t * points[i];
      const std::optional<DistanceSample> s = sampleDistance(layer_, q, min_weight);
      float r = 0.0f, g = 0.0f;
      if (s) {
        g = s->gradient.norm();
        r = g > 0.1f ? s->distance / g : max_r;
      }
      if (!s || !(std::abs(r) < max_r)) {
        acc->cost += max_r2;
        acc->robust += max_robust;
        continue;
      }
      const Eigen::Vector3f normal = s->gradient / g;
      Eigen::Matrix<float, 6, 1> j;
      j.head<3>() = (q - centre_f).cross(normal) * inv_lever;
      j.tail<3>() = normal;
      const float w = 1.0f / (1.0f + r * r * inv_scale2);
      const Vector6d jd = j.cast<double>();
      acc->h.selfadjointView<Eigen::Upper>().rankUpdate(jd, w);
      acc->b += (w * static_cast<double>(r)) * jd;
      acc->weight += w;
      acc->cost += static_cast<double>(r) * r;
      acc->robust += half_scale2 * std::log1p(static_cast<double>(r) * r * inv_scale2);
      ++acc->matched;
    }
  };
  const int threads = points.size() < 500 ? 1 : c.threads;  // not worth a thread below
  auto evaluate = [&](const Eigen::Isometry3d& pose) {
    const Eigen::Isometry3f t = pose.cast<float>();
    std::vector<Accumulator> parts(threads);
    std::vector<std::thread> pool;
    const size_t n = points.size();
    for (int k = 1; k < threads; ++k) {
      pool.emplace_back(evaluateRange, t, n * k / threads, n * (k + 1) / threads, &parts[k]);
    }
    evaluateRange(t, 0, n / threads, &parts[0]);
    for (std::thread& th : pool) th.join();
    // Summed in a fixed order: the same result whatever the timing.
    Accumulator total;
    for (const Accumulator& a : parts) total.add(a);
    const Matrix6d full = total.h.selfadjointView<Eigen::Upper>();
    total.h = full;
    return total;
  };

  const double n_points = static_cast<double>(points.size());
  Accumulator acc = evaluate(world_T_sensor);
  result.matched_before = acc.matched;
  result.residual_before = std::sqrt(acc.cost / n_points);
  if (acc.matched < min_points) {
    result.matched = acc.matched;
    result.residual_after = result.residual_before;
    return finish(Status::kTooFewPoints, std::to_string(acc.matched) +
                                             " points near the surface at the start, fewer than " +
                                             std::to_string(min_points));
  }

  Eigen::Isometry3d pose = world_T_sensor;
  const double robust_before = acc.robust;
  Observed observed;
  for (int it = 0; it < c.iterations; ++it) {
    observed = observedDirections(acc, c.min_observability);
    if (observed.count == 0) break;
    // Gauss-Newton step in the observed eigen-directions only.
    Vector6d x = Vector6d::Zero();
    for (int k = 0; k < 6; ++k) {
      if (!observed.observed[k]) continue;
      const Vector6d v = observed.eigen.eigenvectors().col(k);
      x -= (v.dot(acc.b) / (observed.eigen.eigenvalues()[k] * acc.weight)) * v;
    }
    // The full step, or half or a quarter of it when the robust cost would rise.
    bool improved = false;
    double translation = 0.0, angle = 0.0;
    for (double scale = 1.0; scale >= 0.25 && !improved; scale *= 0.5) {
      const Eigen::Vector3d rotation = scale * x.head<3>() / lever;
      const Eigen::Vector3d shift = scale * x.tail<3>();
      angle = rotation.norm();
      translation = shift.norm();
      Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
      if (angle > 0.0) r = Eigen::AngleAxisd(angle, rotation / angle).toRotationMatrix();
      // q' = r (q - centre) + centre + shift.
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      step.linear() = r;
      step.translation() = centre + shift - r * centre;
      Eigen::Isometry3d candidate = step * pose;
      candidate.linear() = Eigen::Quaterniond(candidate.linear()).normalized().toRotationMatrix();
      Accumulator next = evaluate(candidate);
      if (next.robust <= acc.robust) {
        improved = true;
        pose = candidate;
        acc = std::move(next);
      }
    }
    if (!improved) break;  // no descent left: converged
    result.iterations = it + 1;
    if (translation < c.convergence_translation && angle < c.convergence_rotation) break;
  }
  observed = observedDirections(acc, c.min_observability);
  result.solution = pose;
  result.matched = acc.matched;
  result.constrained_directions = observed.count;
  result.residual_after = std::sqrt(acc.cost / n_points);
  const Eigen::Isometry3d delta = pose * world_T_sensor.inverse();
  result.translation_step = (delta * centre - centre).norm();
  result.rotation_step = rotationAngle(delta.linear());

  std::ostringstream why;
  why.precision(3);
  if (acc.matched < min_points) {
    why << acc.matched << " points matched at the solution, fewer than " << min_points;
    return finish(Status::kTooFewInliers, why.str());
  }
  const double inliers = acc.matched / n_points;
  if (inliers < c.min_inlier_fraction) {
    why << "inlier fraction " << inliers << " below " << c.min_inlier_fraction;
    return finish(Status::kTooFewInliers, why.str());
  }
  if (observed.count < c.min_constrained_directions) {
    why << observed.count << " observed pose directions, fewer than "
        << c.min_constrained_directions;
    return finish(Status::kDegenerate, why.str());
  }
  if (result.translation_step > c.max_translation_step ||
      result.rotation_step > c.max_rotation_step) {
    why << "step of " << result.translation_step << " m, " << result.rotation_step
        << " rad beyond the limits (" << c.max_translation_step << " m, " << c.max_rotation_step
        << " rad)";
    return finish(Status::kStepTooLarge, why.str());
  }
  if (acc.robust > robust_before) {
    why << "robust cost " << acc.robust / n_points << ", not below " << robust_before / n_points;
    return finish(Status::kNotImproved, why.str());
  }
  return finish(Status::kAccepted, "");
}

void IcpCorrection::update(const Eigen::Isometry3d& odom_T_x, const Eigen::Isometry3d& world_T_x) {
  correction_ = world_T_x * odom_T_x.inverse();
  correction_.linear() = Eigen::Quaterniond(correction_.linear()).normalized().toRotationMatrix();
}

bool IcpCorrection::update(const TsdfIcpResult& result, const Eigen::Isometry3d& odom_T_sensor) {
  ++counts_[static_cast<size_t>(result.status)];
  if (result.accepted) update(odom_T_sensor, result.pose);
  return result.accepted;
}

size_t IcpCorrection::rejected() const {
  size_t n = 0;
  for (size_t k = 1; k < counts_.size(); ++k) n += counts_[k];
  return n;
}

std::string IcpCorrection::summary() const {
  std::ostringstream s;
  s << accepted() << " accepted, " << rejected() << " rejected";
  if (rejected() > 0) {
    s << " (";
    bool first = true;
    for (size_t k = 1; k < counts_.size(); ++k) {
      if (counts_[k] == 0) continue;
      s << (first ? "" : ", ") << counts_[k] << " "
        << statusName(static_cast<TsdfIcpResult::Status>(k));
      first = false;
    }
    s << ")";
  }
  return s.str();
}

void IcpCorrection::reset() {
  correction_ = Eigen::Isometry3d::Identity();
  counts_.fill(0);
  integrated_sweeps_ = 0;
}

IcpIntegrationResult integrateWithIcp(const common::PointCloud& sweep,
                                      const SensorPoseFunction& odom_T_sensor_at,
                                      const TsdfIcp* icp, IcpCorrection* correction,
                                      TsdfIntegrator* integrator) {
  if (correction == nullptr || integrator == nullptr) {
    throw std::invalid_argument("integrateWithIcp: no correction or no integrator");
  }
  if (icp != nullptr && &icp->layer() != integrator->layer()) {
    throw std::invalid_argument("integrateWithIcp: the ICP and the integrator use other layers");
  }
  IcpIntegrationResult out;
  const Eigen::Isometry3d odom_T_sensor = odom_T_sensor_at(sweep.stamp);
  if (icp != nullptr && icp->config().enabled && integrator->layer()->blockCount() > 0 &&
      correction->integratedSweeps() >= static_cast<size_t>(icp->config().min_map_sweeps)) {
    // The correction is constant over the sweep: deskewing with the odometry
    // alone equals deskewing with the corrected motion.
    std::vector<Eigen::Vector3f> points;
    points.reserve(sweep.size());
    SweepPoses poses(sweep, odom_T_sensor_at);
    const Eigen::Isometry3f stamp_T_odom = poses.atStamp().inverse().cast<float>();
    for (size_t i = 0; i < sweep.size(); ++i) {
      if (sweep.isValid(i)) points.push_back(stamp_T_odom * (poses.at(i) * sweep.points[i]));
    }
    out.icp = icp->align(points, correction->apply(odom_T_sensor));
    out.icp_run = true;
    correction->update(out.icp, odom_T_sensor);
  }
  const Eigen::Isometry3d c = correction->correction();
  out.world_T_sensor = c * odom_T_sensor;
  out.stats = integrator->integrateSweep(
      sweep, [&](double t) -> Eigen::Isometry3d { return c * odom_T_sensor_at(t); });
  if (out.stats.integrated > 0) correction->countIntegratedSweep();
  return out;
}

}  // namespace tsdf
}  // namespace hull_modelling
