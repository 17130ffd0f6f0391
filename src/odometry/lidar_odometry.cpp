#include "hull_modelling/odometry/lidar_odometry.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Eigenvalues>

#include "hull_modelling/common/timing.h"

namespace hull_modelling {
namespace odometry {

namespace {

// The motion `m` scaled to a fraction s of itself (s may exceed 1).
Eigen::Isometry3d scaleMotion(const Eigen::Isometry3d& m, double s) {
  const Eigen::AngleAxisd aa(m.rotation());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::AngleAxisd(aa.angle() * s, aa.axis()).toRotationMatrix();
  out.translation() = s * m.translation();
  return out;
}

struct PointToLine {
  PointToLine(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& d,
              double w)
      : p_(p), a_(a), d_(d), w_(w) {}
  template <typename T>
  bool operator()(const T* q, const T* t, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rot(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> trans(t);
    const Eigen::Matrix<T, 3, 1> v = rot * p_.cast<T>() + trans - a_.cast<T>();
    const Eigen::Matrix<T, 3, 1> c = v.cross(d_.cast<T>());
    for (int i = 0; i < 3; ++i) r[i] = T(w_) * c[i];
    return true;
  }
  Eigen::Vector3d p_, a_, d_;
  double w_;
};

struct PointToPlane {
  PointToPlane(const Eigen::Vector3d& p, const Eigen::Vector3d& c, const Eigen::Vector3d& n,
               double w)
      : p_(p), c_(c), n_(n), w_(w) {}
  template <typename T>
  bool operator()(const T* q, const T* t, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rot(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> trans(t);
    r[0] = T(w_) * n_.cast<T>().dot(rot * p_.cast<T>() + trans - c_.cast<T>());
    return true;
  }
  Eigen::Vector3d p_, c_, n_;
  double w_;
};

struct MotionPrior {
  MotionPrior(const Eigen::Quaterniond& q, const Eigen::Vector3d& t, double sigma_t, double sigma_r)
      : q_inv_(q.conjugate()), t_(t), wt_(1.0 / sigma_t), wr_(1.0 / sigma_r) {}
  template <typename T>
  bool operator()(const T* q, const T* t, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rot(q);
    const Eigen::Quaternion<T> d = q_inv_.cast<T>() * rot;
    for (int i = 0; i < 3; ++i) {
      r[i] = T(wt_) * (t[i] - T(t_[i]));
      r[3 + i] = T(2.0 * wr_) * d.vec()[i] * (d.w() < T(0) ? T(-1) : T(1));
    }
    return true;
  }
  Eigen::Quaterniond q_inv_;
  Eigen::Vector3d t_;
  double wt_, wr_;
};

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Fits the k neighbours: mean and eigen decomposition of their covariance
// (eigenvalues in increasing order).
void fitNeighbours(const LocalMap& map, const size_t* idx, size_t k, Eigen::Vector3d* mean,
                   Eigen::Vector3d* values, Eigen::Matrix3d* vectors) {
  *mean = Eigen::Vector3d::Zero();
  for (size_t j = 0; j < k; ++j) *mean += map.points()[idx[j]].cast<double>();
  *mean /= static_cast<double>(k);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t j = 0; j < k; ++j) {
    const Eigen::Vector3d d = map.points()[idx[j]].cast<double>() - *mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov / static_cast<double>(k));
  *values = es.eigenvalues();
  *vectors = es.eigenvectors();
}

}  // namespace

LidarOdometry::LidarOdometry(const OdometryConfig& config)
    : config_(config),
      edge_map_(config.map_cell_size, config.map_voxel_size),
      plane_map_(config.map_cell_size, config.map_voxel_size) {
  if (config_.asynchronous_mapping) mapping_thread_ = std::thread([this] { mappingLoop(); });
}

LidarOdometry::~LidarOdometry() {
  {
    std::lock_guard<std::mutex> lock(map_mutex_);
    stop_ = true;
  }
  jobs_cv_.notify_all();
  if (mapping_thread_.joinable()) mapping_thread_.join();
}

void LidarOdometry::reset() {
  waitForMapping();
  std::lock_guard<std::mutex> lock(map_mutex_);
  edge_map_.clear();
  plane_map_.clear();
  local_maps_ = LocalMaps();
  trajectory_ = common::Trajectory();
  sensor_poses_.clear();
  last_edges_.clear();
  first_sweep_ = FeatureSet();
  sweeps_since_rebuild_ = 0;
}

void LidarOdometry::waitForMapping() {
  if (!config_.asynchronous_mapping) return;
  std::unique_lock<std::mutex> lock(map_mutex_);
  jobs_cv_.wait(lock, [this] { return jobs_.empty() && !job_running_; });
}

LidarOdometry::LocalMaps LidarOdometry::currentLocalMaps() const {
  std::lock_guard<std::mutex> lock(map_mutex_);
  return local_maps_;
}

std::vector<Eigen::Vector3f> LidarOdometry::mapPoints() const {
  std::lock_guard<std::mutex> lock(map_mutex_);
  return edge_map_.all();
}

std::vector<Eigen::Vector3f> LidarOdometry::localMapPoints() const {
  const LocalMaps maps = currentLocalMaps();
  return maps.edges ? maps.edges->points() : std::vector<Eigen::Vector3f>();
}

void LidarOdometry::runJob(const Job& job) {
  std::vector<Eigen::Vector3f> edges, planes;
  std::vector<float> edge_scores, plane_scores;
  {
    std::lock_guard<std::mutex> lock(map_mutex_);
    if (job.replace) {
      edge_map_.clear();
      plane_map_.clear();
    }
    const float rate = static_cast<float>(config_.consistency_rate);
    edge_map_.updateScores(job.scored_edges, job.edge_r2, rate);
    plane_map_.updateScores(job.scored_planes, job.plane_r2, rate);
    edge_map_.insert(job.edges);
    plane_map_.insert(job.planes);
    if (!job.rebuild) return;
    edges = edge_map_.extract(job.centre, config_.local_map_radius, &edge_scores);
    if (config_.features.planes) {
      planes = plane_map_.extract(job.centre, config_.local_map_radius, &plane_scores);
    }
  }
  LocalMaps maps;
  maps.edges = std::make_shared<LocalMap>(std::move(edges), std::move(edge_scores));
  maps.planes = std::make_shared<LocalMap>(std::move(planes), std::move(plane_scores));
  std::lock_guard<std::mutex> lock(map_mutex_);
  local_maps_ = maps;
}

void LidarOdometry::mappingLoop() {
  std::unique_lock<std::mutex> lock(map_mutex_);
  while (true) {
    jobs_cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
    if (stop_) return;
    std::vector<Job> jobs;
    jobs.swap(jobs_);
    job_running_ = true;
    lock.unlock();
    // Only the newest rebuild matters; every insertion must happen.
    for (size_t i = 0; i < jobs.size(); ++i) {
      Job& j = jobs[i];
      bool later_rebuild = false;
      for (size_t k = i + 1; k < jobs.size(); ++k) later_rebuild |= jobs[k].rebuild;
      if (later_rebuild) j.rebuild = false;
      runJob(j);
    }
    lock.lock();
    job_running_ = false;
    jobs_cv_.notify_all();
  }
}

void LidarOdometry::scoreMap(const Residuals& residuals, const LocalMaps& maps, Job* job) const {
  const float rate = static_cast<float>(config_.consistency_rate);
  // The mean squared residual of each local map point this sweep, folded into
  // its score here and, through the job, in the global map.
  auto score = [rate](const std::vector<uint32_t>& index, const std::vector<float>& r2,
                      LocalMap* map, std::vector<Eigen::Vector3f>* points,
                      std::vector<float>* values) {
    std::vector<std::pair<uint32_t, float>> pairs(index.size());
    for (size_t i = 0; i < index.size(); ++i) pairs[i] = {index[i], r2[i]};
    std::sort(pairs.begin(), pairs.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t i = 0; i < pairs.size();) {
      size_t j = i;
      double sum = 0.0;
      for (; j < pairs.size() && pairs[j].first == pairs[i].first; ++j) sum += pairs[j].second;
      const float mean = static_cast<float>(sum / static_cast<double>(j - i));
      float& s = map->scores()[pairs[i].first];
      s += rate * (mean - s);
      points->push_back(map->points()[pairs[i].first]);
      values->push_back(mean);
      i = j;
    }
  };
  if (maps.edges) {
    score(residuals.edge_index, residuals.edge_r2, maps.edges.get(), &job->scored_edges,
          &job->edge_r2);
  }
  if (maps.planes) {
    score(residuals.plane_index, residuals.plane_r2, maps.planes.get(), &job->scored_planes,
          &job->plane_r2);
  }
}

WeakDirections weakDirections(const Eigen::Matrix<double, 6, 6>& information, double sigma_rotation,
                              double sigma_translation, double threshold,
                              const Eigen::Matrix3d& to_frame) {
  Eigen::Matrix<double, 6, 1> s;
  s << Eigen::Vector3d::Constant(sigma_rotation), Eigen::Vector3d::Constant(sigma_translation);
  // In units of the prior's information: 1 where the scene says as much as the prior.
  const Eigen::Matrix<double, 6, 6> whitened = s.asDiagonal() * information * s.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(whitened);
  WeakDirections weak;
  weak.ratio = eig.eigenvalues()[0];
  for (int i = 0; i < 6; ++i) weak.count += eig.eigenvalues()[i] < threshold;
  const Eigen::Matrix<double, 6, 1> v = eig.eigenvectors().col(0);
  weak.rotation = v.head<3>().norm() > v.tail<3>().norm();
  const Eigen::Vector3d axis = to_frame * (weak.rotation ? v.head<3>() : v.tail<3>());
  // One sign for a direction: its largest component positive.
  Eigen::Index largest;
  axis.cwiseAbs().maxCoeff(&largest);
  weak.axis = (axis[largest] < 0 ? -1.0 : 1.0) * axis.normalized();
  return weak;
}

size_t LidarOdometry::solve(const std::vector<Eigen::Vector3f>& edges,
                            const std::vector<Eigen::Vector3f>& planes, const LocalMaps& maps,
                            const Eigen::Isometry3d& prior, double prior_scale, int passes,
                            Eigen::Isometry3d* pose, Residuals* residuals,
                            Eigen::Matrix<double, 6, 6>* information) const {
  const OdometryConfig& c = config_;
  Eigen::Quaterniond q(pose->rotation());
  Eigen::Vector3d t = pose->translation();
  const Eigen::Quaterniond q_prior(prior.rotation());
  const size_t k = static_cast<size_t>(std::max(2, c.neighbours));
  std::vector<size_t> idx(k);
  std::vector<float> d2(k);
  const float max_d2 = static_cast<float>(c.max_neighbour_distance * c.max_neighbour_distance);
  const double consistency2 = c.consistency_sigma * c.consistency_sigma;
  // Weight of a correspondence from the scores of its neighbours.
  auto consistency = [&](const LocalMap& map) {
    if (consistency2 <= 0) return 1.0;
    double score = 0.0;
    for (size_t j = 0; j < k; ++j) score += map.scores()[idx[j]];
    return consistency2 / (consistency2 + score / static_cast<double>(k));
  };
  // The correspondences of the last pass, to measure their residuals and information.
  struct Used {
    bool plane;
    Eigen::Vector3d p, a, d;  // point; line point and direction, or plane centre and normal
    size_t first;             // of its neighbours in `neighbours`
    double weight;
  };
  std::vector<Used> last;
  std::vector<uint32_t> neighbours;
  size_t used = 0;
  const int pass_count = std::max(1, passes);
  for (int pass = 0; pass < pass_count; ++pass) {
    const bool keep = (residuals || information) && pass + 1 == pass_count;
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    ceres::EigenQuaternionManifold manifold;
    problem.AddParameterBlock(q.coeffs().data(), 4, &manifold);
    problem.AddParameterBlock(t.data(), 3);
    // Residuals are in units of correspondence_sigma.
    ceres::CauchyLoss cauchy(c.robust_loss / c.correspondence_sigma);
    ceres::LossFunction* loss = &cauchy;
    const Eigen::Matrix3d r = q.toRotationMatrix();
    used = 0;
    if (maps.edges && maps.edges->size() >= k) {
      for (const Eigen::Vector3f& pf : edges) {
        const Eigen::Vector3d p = pf.cast<double>();
        const Eigen::Vector3f w = (r * p + t).cast<float>();
        if (maps.edges->nearest(w, k, idx.data(), d2.data()) < k || d2[k - 1] > max_d2) continue;
        Eigen::Vector3d mean, values;
        Eigen::Matrix3d vectors;
        fitNeighbours(*maps.edges, idx.data(), k, &mean, &values, &vectors);
        // A line: long, thin (neighbours within a few cm of it) and clearly 1-D.
        if (values[2] < c.linearity * values[1] ||
            values[1] > c.max_fit_spread * c.max_fit_spread ||
            values[2] < c.min_fit_extent * c.min_fit_extent) {
          continue;
        }
        const double weight =
            consistency(*maps.edges) / ((1.0 + p.norm() / c.near_range) * c.correspondence_sigma);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointToLine, 3, 4, 3>(
                                     new PointToLine(p, mean, vectors.col(2), weight)),
                                 loss, q.coeffs().data(), t.data());
        ++used;
        if (keep) {
          last.push_back(Used{false, p, mean, vectors.col(2), neighbours.size(), weight});
          if (residuals) neighbours.insert(neighbours.end(), idx.begin(), idx.end());
        }
      }
    }
    if (maps.planes && maps.planes->size() >= k) {
      for (const Eigen::Vector3f& pf : planes) {
        const Eigen::Vector3d p = pf.cast<double>();
        const Eigen::Vector3f w = (r * p + t).cast<float>();
        if (maps.planes->nearest(w, k, idx.data(), d2.data()) < k || d2[k - 1] > max_d2) continue;
        Eigen::Vector3d mean, values;
        Eigen::Matrix3d vectors;
        fitNeighbours(*maps.planes, idx.data(), k, &mean, &values, &vectors);
        // A plane: flat and spread in two directions, not the points of one ring.
        if (values[0] > c.planarity * values[1] ||
            values[0] > c.max_fit_spread * c.max_fit_spread ||
            values[1] < c.min_fit_extent * c.min_fit_extent) {
          continue;
        }
        const double weight =
            consistency(*maps.planes) / ((1.0 + p.norm() / c.near_range) * c.correspondence_sigma);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointToPlane, 1, 4, 3>(
                                     new PointToPlane(p, mean, vectors.col(0), weight)),
                                 loss, q.coeffs().data(), t.data());
        ++used;
        if (keep) {
          last.push_back(Used{true, p, mean, vectors.col(0), neighbours.size(), weight});
          if (residuals) neighbours.insert(neighbours.end(), idx.begin(), idx.end());
        }
      }
    }
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<MotionPrior, 6, 4, 3>(
            new MotionPrior(q_prior, prior.translation(), prior_scale * c.prior_translation_sigma,
                            prior_scale * c.prior_rotation_sigma)),
        nullptr, q.coeffs().data(), t.data());
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = c.solver_iterations;
    options.num_threads = std::max(1, c.threads);
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    q.normalize();
  }
  pose->linear() = q.toRotationMatrix();
  pose->translation() = t;
  if (information) {
    // Gauss-Newton information of the correspondences at the solution (Cauchy
    // weights included), for a perturbation [rotation about the sensor, translation].
    information->setZero();
    const double a2 = std::pow(c.robust_loss / c.correspondence_sigma, 2);
    for (const Used& u : last) {
      const Eigen::Vector3d x = pose->linear() * u.p;  // about the sensor
      const Eigen::Vector3d v = x + t - u.a;
      Eigen::Matrix<double, 3, 6> j = Eigen::Matrix<double, 3, 6>::Zero();
      double r2;
      if (u.plane) {
        j.block<1, 3>(0, 0) = u.weight * x.cross(u.d).transpose();
        j.block<1, 3>(0, 3) = u.weight * u.d.transpose();
        r2 = std::pow(u.weight * u.d.dot(v), 2);
      } else {
        const Eigen::Matrix3d dx = skew(u.d);
        j.block<3, 3>(0, 0) = u.weight * dx * skew(x);
        j.block<3, 3>(0, 3) = -u.weight * dx;
        r2 = (u.weight * v.cross(u.d)).squaredNorm();
      }
      *information += (j.transpose() * j) / (1.0 + r2 / a2);
    }
  }
  if (residuals) {
    *residuals = Residuals();
    for (const Used& u : last) {
      const Eigen::Vector3d v = *pose * u.p - u.a;
      const float r2 =
          static_cast<float>(u.plane ? std::pow(u.d.dot(v), 2) : v.cross(u.d).squaredNorm());
      std::vector<uint32_t>& index = u.plane ? residuals->plane_index : residuals->edge_index;
      std::vector<float>& values = u.plane ? residuals->plane_r2 : residuals->edge_r2;
      for (size_t j = 0; j < k; ++j) {
        index.push_back(neighbours[u.first + j]);
        values.push_back(r2);
      }
    }
  }
  return used;
}

OdometryResult LidarOdometry::process(const common::PointCloud& sweep) {
  common::Stopwatch watch;
  OdometryResult result;
  result.stamp = sweep.stamp;
  const OdometryConfig& c = config_;
  if (!trajectory_.empty() && !(sweep.stamp > trajectory_.endTime())) {
    reset();
    result.status = OdometryResult::Status::kReset;
    result.message = "time went backwards; odometry restarted";
  }
  const FeatureSet features = extractFeatures(sweep, c.features);
  result.edges = features.edges.size();
  result.planes = features.planes.size();
  if (features.usable_points == 0) {
    result.status = OdometryResult::Status::kSkipped;
    result.message = "sweep has no usable point (empty, all NaN or out of range)";
    result.odom_T_base = trajectory_.empty() ? Eigen::Isometry3d::Identity()
                                             : trajectory_.poses().back().transform();
    result.seconds = watch.seconds();
    return result;
  }

  // Constant-velocity prediction of this sweep's start pose, and the motion
  // across the sweep used to deskew it.
  const size_t n = sensor_poses_.size();
  Eigen::Isometry3d predicted = n ? sensor_poses_.back() : c.base_T_sensor;
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();  // previous start -> this start
  const double dt = n ? sweep.stamp - trajectory_.poses().back().stamp : 0.0;
  if (n >= 2) {
    const double t1 = trajectory_.poses()[n - 1].stamp, t0 = trajectory_.poses()[n - 2].stamp;
    const Eigen::Isometry3d last_step = sensor_poses_[n - 2].inverse() * sensor_poses_[n - 1];
    step = scaleMotion(last_step, dt / (t1 - t0));
    predicted = sensor_poses_.back() * step;
  }
  // Each point moved to the sensor pose at the sweep start, the sensor moving by
  // `motion` over dt seconds.
  auto deskew = [&](const std::vector<Eigen::Vector3f>& in, const std::vector<float>& times,
                    const Eigen::Isometry3d& motion, std::vector<Eigen::Vector3f>* out) {
    out->resize(in.size());
    for (size_t i = 0; i < in.size(); ++i) {
      if (!c.deskew || dt <= 0) {
        (*out)[i] = in[i];
        continue;
      }
      const Eigen::Isometry3d m = scaleMotion(motion, times[i] / dt);
      (*out)[i] = (m * in[i].cast<double>()).cast<float>();
    }
  };
  auto transformed = [](const Eigen::Isometry3d& t, const std::vector<Eigen::Vector3f>& in) {
    std::vector<Eigen::Vector3f> out;
    out.reserve(in.size());
    for (const Eigen::Vector3f& p : in) out.push_back((t * p.cast<double>()).cast<float>());
    return out;
  };
  std::vector<Eigen::Vector3f> edges, planes;
  deskew(features.edges, features.edge_times, step, &edges);
  deskew(features.planes, features.plane_times, step, &planes);

  Eigen::Isometry3d pose = predicted;
  const bool first = n == 0;
  // Until two poses give a velocity the prediction is only a guess: loosen it.
  const double prior_scale = n >= 2 ? 1.0 : 10.0;
  bool replace_map = false;
  std::vector<Eigen::Vector3f> first_edges, first_planes;  // the first sweep, deskewed
  const LocalMaps maps = currentLocalMaps();
  Residuals residuals;  // of the last registration against `maps`
  Residuals* scored = c.consistency_sigma > 0 ? &residuals : nullptr;
  Eigen::Matrix<double, 6, 6> information;  // of the last registration
  if (first) {
    if (result.status != OdometryResult::Status::kReset) {
      result.status = OdometryResult::Status::kFirst;
    }
    // Kept raw: it can be deskewed once the second sweep gives the velocity.
    first_sweep_ = features;
  } else if (edges.size() < c.min_edges || !maps.edges) {
    result.status = OdometryResult::Status::kFeatureless;
    result.message = "only " + std::to_string(edges.size()) + " edges (at least " +
                     std::to_string(c.min_edges) + " needed); following the motion prior";
  } else {
    result.correspondences = solve(edges, planes, maps, predicted, prior_scale,
                                   c.association_passes, &pose, scored, &information);
    if (c.deskew && dt > 0) {
      // Deskew with the motion just found. After the second sweep, the first one
      // (mapped raw) is deskewed with the same velocity and the second sweep is
      // registered again against it, so the map starts without smear.
      const Eigen::Isometry3d found = sensor_poses_.back().inverse() * pose;
      deskew(features.edges, features.edge_times, found, &edges);
      deskew(features.planes, features.plane_times, found, &planes);
      if (n == 1) {
        std::vector<Eigen::Vector3f> e0, p0;
        deskew(first_sweep_.edges, first_sweep_.edge_times, found, &e0);
        deskew(first_sweep_.planes, first_sweep_.plane_times, found, &p0);
        first_edges = transformed(sensor_poses_.front(), e0);
        first_planes = transformed(sensor_poses_.front(), p0);
        LocalMaps initial;
        initial.edges = std::make_shared<LocalMap>(first_edges);
        initial.planes = std::make_shared<LocalMap>(first_planes);
        result.correspondences = solve(edges, planes, initial, predicted, prior_scale,
                                       c.association_passes, &pose, nullptr, &information);
        replace_map = true;
      } else if (c.refine_after_deskew &&
                 (found.translation() - step.translation()).norm() > 0.005) {
        // The motion differs from the prediction used to deskew: register again.
        result.correspondences =
            solve(edges, planes, maps, predicted, prior_scale, 1, &pose, scored, &information);
        const Eigen::Isometry3d again = sensor_poses_.back().inverse() * pose;
        deskew(features.edges, features.edge_times, again, &edges);
        deskew(features.planes, features.plane_times, again, &planes);
      }
    }
    result.status = OdometryResult::Status::kTracking;
    if (c.weak_direction_ratio > 0) {
      // Told in base_link, the axes the robot's operator knows.
      const Eigen::Matrix3d odom_R_base = pose.linear() * c.base_T_sensor.linear().transpose();
      result.weak = weakDirections(information, prior_scale * c.prior_rotation_sigma,
                                   prior_scale * c.prior_translation_sigma, c.weak_direction_ratio,
                                   odom_R_base.transpose());
      if (result.weak.count > 0) {
        char text[256];
        const Eigen::Vector3d& a = result.weak.axis;
        std::snprintf(text, sizeof(text),
                      "the scene fixes %d of 6 degrees of freedom less than the motion prior "
                      "(weakest: %s base_link (%.2f, %.2f, %.2f), %.2g of the prior's "
                      "information); there the pose mostly follows the prior",
                      result.weak.count, result.weak.rotation ? "rotation about" : "position along",
                      a.x(), a.y(), a.z(), result.weak.ratio);
        result.message = text;
      }
    }
  }

  // Register this sweep's features into the map.
  if (result.status != OdometryResult::Status::kFeatureless) {
    Job job;
    job.edges = transformed(pose, edges);
    job.planes = transformed(pose, planes);
    last_edges_ = job.edges;
    job.replace = replace_map;
    // The first two sweeps restart the map: nothing to score yet.
    if (!replace_map && c.consistency_sigma > 0 &&
        result.status == OdometryResult::Status::kTracking) {
      scoreMap(residuals, maps, &job);
    }
    if (replace_map) {
      job.edges.insert(job.edges.end(), first_edges.begin(), first_edges.end());
      job.planes.insert(job.planes.end(), first_planes.begin(), first_planes.end());
      first_sweep_ = FeatureSet();
    }
    job.centre = pose.translation().cast<float>();
    const Eigen::Isometry3d moved = last_rebuild_pose_.inverse() * pose;
    ++sweeps_since_rebuild_;
    job.rebuild = first || replace_map || !maps.edges ||
                  moved.translation().norm() > c.local_map_update_distance ||
                  Eigen::AngleAxisd(moved.rotation()).angle() > c.local_map_update_angle ||
                  sweeps_since_rebuild_ >= c.local_map_update_sweeps;
    if (job.rebuild) {
      last_rebuild_pose_ = pose;
      sweeps_since_rebuild_ = 0;
    }
    if (c.asynchronous_mapping && !first) {
      {
        std::lock_guard<std::mutex> lock(map_mutex_);
        jobs_.push_back(std::move(job));
      }
      jobs_cv_.notify_all();
    } else {
      runJob(job);
    }
  }
  sensor_poses_.push_back(pose);
  result.odom_T_base = pose * c.base_T_sensor.inverse();
  trajectory_.push_back(common::StampedPose::fromTransform(sweep.stamp, result.odom_T_base));
  result.seconds = watch.seconds();
  return result;
}

}  // namespace odometry
}  // namespace hull_modelling
