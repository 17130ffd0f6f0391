#include "hull_modelling/fusion/mono_odometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace hull_modelling {
namespace fusion {

namespace {

constexpr int kNone = -1;

// Keypoints bucketed by pixel for the search around predicted pixels.
class Grid {
 public:
  void build(const std::vector<Eigen::Vector2d>& px, int width, int height) {
    cols_ = std::max(1, (width + kCell - 1) / kCell);
    rows_ = std::max(1, (height + kCell - 1) / kCell);
    cells_.assign(static_cast<size_t>(cols_ * rows_), {});
    for (size_t i = 0; i < px.size(); ++i) {
      const int c = std::clamp(static_cast<int>(px[i].x() / kCell), 0, cols_ - 1);
      const int r = std::clamp(static_cast<int>(px[i].y() / kCell), 0, rows_ - 1);
      cells_[r * cols_ + c].push_back(static_cast<int>(i));
    }
  }
  template <typename F>
  void near(const Eigen::Vector2d& p, double radius, F&& f) const {
    const int c0 = std::max(0, static_cast<int>((p.x() - radius) / kCell));
    const int c1 = std::min(cols_ - 1, static_cast<int>((p.x() + radius) / kCell));
    const int r0 = std::max(0, static_cast<int>((p.y() - radius) / kCell));
    const int r1 = std::min(rows_ - 1, static_cast<int>((p.y() + radius) / kCell));
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        for (int i : cells_[r * cols_ + c]) f(i);
      }
    }
  }

 private:
  static constexpr int kCell = 16;
  int cols_ = 1, rows_ = 1;
  std::vector<std::vector<int>> cells_;
};

struct Frame {
  std::vector<cv::KeyPoint> keypoints;
  std::vector<Eigen::Vector2d> raw;  ///< detected pixels
  std::vector<Eigen::Vector2d> px;   ///< undistorted pixels
  cv::Mat descriptors;
  std::vector<int> point;  ///< map point of each keypoint, or kNone
  Grid grid;
  Eigen::Isometry3d camera_T_world = Eigen::Isometry3d::Identity();
  double stamp = 0.0;
};

struct MapPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  cv::Mat descriptor;                         ///< of its latest observation
  std::vector<std::pair<int, int>> observed;  ///< (keyframe id, keypoint)
};

struct Keyframe {
  int id = 0;
  Frame frame;
  size_t points = 0;  ///< map points it sees
};

// The reprojection error of a point in a camera (undistorted pixels).
struct Reprojection {
  Reprojection(const Eigen::Vector2d& px, double fx, double fy, double cx, double cy)
      : u(px.x()), v(px.y()), fx(fx), fy(fy), cx(cx), cy(cy) {}
  template <typename T>
  bool operator()(const T* q, const T* t, const T* x, T* r) const {
    // q: Eigen quaternion (x, y, z, w) of camera_T_world, t its translation.
    const Eigen::Quaternion<T> rot(q[3], q[0], q[1], q[2]);
    const Eigen::Matrix<T, 3, 1> p =
        rot * Eigen::Matrix<T, 3, 1>(x[0], x[1], x[2]) + Eigen::Matrix<T, 3, 1>(t[0], t[1], t[2]);
    if (p.z() <= T(1e-9)) return false;
    r[0] = T(fx) * p.x() / p.z() + T(cx) - T(u);
    r[1] = T(fy) * p.y() / p.z() + T(cy) - T(v);
    return true;
  }
  double u, v, fx, fy, cx, cy;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  return v[h];
}

// The linear (DLT) triangulation of a point seen along a ray in each of two cameras.
bool triangulate(const Eigen::Isometry3d& a_T_w, const Eigen::Isometry3d& b_T_w,
                 const Eigen::Vector3d& ray_a, const Eigen::Vector3d& ray_b, Eigen::Vector3d* x) {
  Eigen::Matrix4d m;
  const Eigen::Matrix<double, 3, 4> pa = a_T_w.matrix().topRows<3>();
  const Eigen::Matrix<double, 3, 4> pb = b_T_w.matrix().topRows<3>();
  m.row(0) = ray_a.x() * pa.row(2) - ray_a.z() * pa.row(0);
  m.row(1) = ray_a.y() * pa.row(2) - ray_a.z() * pa.row(1);
  m.row(2) = ray_b.x() * pb.row(2) - ray_b.z() * pb.row(0);
  m.row(3) = ray_b.y() * pb.row(2) - ray_b.z() * pb.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(m, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return false;
  *x = h.head<3>() / h.w();
  return x->allFinite();
}

}  // namespace

void MonoOdometryConfig::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("mono odometry: " + what);
  };
  if (features < 50) fail("features must be at least 50");
  if (!(scale_factor > 1.0 && scale_factor < 2.0)) fail("scale_factor must be in (1, 2)");
  if (levels < 1 || levels > 16) fail("levels must be in [1, 16]");
  if (!(clahe_clip > 0) || clahe_tiles < 1) fail("clahe_clip and clahe_tiles must be positive");
  if (max_hamming < 1 || max_hamming > 256) fail("max_hamming must be in [1, 256]");
  if (!(ratio > 0 && ratio <= 1)) fail("ratio must be in (0, 1]");
  if (!(search_radius > 0)) fail("search_radius must be positive");
  if (!(init_min_parallax > 0) || !(init_min_angle > 0))
    fail("the parallax checks must be positive");
  if (init_min_points < 8) fail("init_min_points must be at least 8");
  if (!(reprojection_px > 0)) fail("reprojection_px must be positive");
  if (min_tracked < 6) fail("min_tracked must be at least 6");
  if (lost_frames < 1) fail("lost_frames must be at least 1");
  if (!(keyframe_ratio > 0 && keyframe_ratio < 1)) fail("keyframe_ratio must be in (0, 1)");
  if (keyframe_max_gap < 1) fail("keyframe_max_gap must be at least 1");
  if (!(min_point_angle > 0)) fail("min_point_angle must be positive");
  if (window < 2) fail("window must be at least 2");
  if (ba_iterations < 0) fail("ba_iterations must not be negative");
  if (max_keyframes < window) fail("max_keyframes must be at least window");
}

struct MonoOdometry::Impl {
  Impl(const frames::CameraModel& camera, const MonoOdometryConfig& config)
      : camera(camera), config(config) {
    config.validate();
    if (camera.width == 0 || camera.height == 0 || !(camera.fx > 0) || !(camera.fy > 0)) {
      throw std::invalid_argument("mono odometry: the camera needs a size and focal lengths");
    }
    orb = cv::ORB::create(config.features, static_cast<float>(config.scale_factor), config.levels);
    clahe = cv::createCLAHE(config.clahe_clip, cv::Size(config.clahe_tiles, config.clahe_tiles));
    k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  }

  Frame detect(const frames::GrayImage& image, double stamp) const {
    if (image.width != static_cast<int>(camera.width) ||
        image.height != static_cast<int>(camera.height) ||
        image.data.size() != static_cast<size_t>(image.width) * image.height) {
      throw std::invalid_argument("mono odometry: an image of " + std::to_string(image.width) +
                                  " x " + std::to_string(image.height) + ", the camera's is " +
                                  std::to_string(camera.width) + " x " +
                                  std::to_string(camera.height));
    }
    const cv::Mat in(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data.data()));
    cv::Mat grey;
    if (config.clahe) {
      clahe->apply(in, grey);
    } else {
      grey = in;
    }
    Frame f;
    f.stamp = stamp;
    orb->detectAndCompute(grey, cv::noArray(), f.keypoints, f.descriptors);
    f.raw.reserve(f.keypoints.size());
    for (const cv::KeyPoint& kp : f.keypoints) f.raw.emplace_back(kp.pt.x, kp.pt.y);
    f.px = camera.undistort(f.raw);
    f.point.assign(f.keypoints.size(), kNone);
    f.grid.build(f.px, image.width, image.height);
    return f;
  }

  Eigen::Vector3d ray(const Eigen::Vector2d& px) const {
    return Eigen::Vector3d((px.x() - camera.cx) / camera.fx, (px.y() - camera.cy) / camera.fy, 1.0);
  }
  bool project(const Eigen::Isometry3d& c_T_w, const Eigen::Vector3d& x, Eigen::Vector2d* px,
               double* depth = nullptr) const {
    const Eigen::Vector3d p = c_T_w * x;
    if (!(p.z() > 1e-6)) return false;
    *px = Eigen::Vector2d(camera.fx * p.x() / p.z() + camera.cx,
                          camera.fy * p.y() / p.z() + camera.cy);
    if (depth) *depth = p.z();
    return px->x() >= 0 && px->y() >= 0 && px->x() < camera.width && px->y() < camera.height;
  }

  // Matches of the descriptors `a` (rows ia) to `b` (rows ib): the best in b
  // for each row of a, under max_hamming and the ratio test, each row of b once.
  std::vector<std::pair<int, int>> matchSets(const cv::Mat& a, const std::vector<int>& ia,
                                             const cv::Mat& b, const std::vector<int>& ib) const {
    std::vector<std::pair<int, int>> out;
    if (ia.empty() || ib.size() < 2) return out;
    cv::Mat da(static_cast<int>(ia.size()), a.cols, a.type()),
        db(static_cast<int>(ib.size()), b.cols, b.type());
    for (size_t i = 0; i < ia.size(); ++i) a.row(ia[i]).copyTo(da.row(static_cast<int>(i)));
    for (size_t i = 0; i < ib.size(); ++i) b.row(ib[i]).copyTo(db.row(static_cast<int>(i)));
    std::vector<std::vector<cv::DMatch>> knn;
    matcher.knnMatch(da, db, knn, 2);
    std::unordered_map<int, std::pair<int, float>> best;  // b row -> (a row, distance)
    for (const auto& m : knn) {
      if (m.size() < 2 || m[0].distance > config.max_hamming ||
          m[0].distance > config.ratio * m[1].distance) {
        continue;
      }
      auto it = best.find(m[0].trainIdx);
      if (it == best.end() || m[0].distance < it->second.second) {
        best[m[0].trainIdx] = {m[0].queryIdx, m[0].distance};
      }
    }
    for (const auto& [j, v] : best) out.emplace_back(ia[v.first], ib[j]);
    return out;
  }

  MonoFrame output(const Frame& f, TrackingState state) const {
    MonoFrame out;
    out.state = state;
    out.map_id = map_id;
    out.keypoints = f.keypoints.size();
    if (state != TrackingState::kTracking) return out;
    out.has_pose = true;
    out.world_T_camera = f.camera_T_world.inverse();
    for (size_t i = 0; i < f.point.size(); ++i) {
      if (f.point[i] == kNone) continue;
      const auto it = points.find(f.point[i]);
      if (it == points.end()) continue;
      out.features.push_back(TrackedFeature{f.camera_T_world * it->second.position, f.raw[i],
                                            static_cast<uint64_t>(f.point[i])});
    }
    out.tracked = out.features.size();
    return out;
  }

  // --- initialisation

  MonoFrame initialise(Frame cur) {
    if (!reference || static_cast<int>(cur.keypoints.size()) < config.init_min_points) {
      if (static_cast<int>(cur.keypoints.size()) >= config.init_min_points)
        reference = std::move(cur);
      return output(reference ? *reference : cur, TrackingState::kInitializing);
    }
    std::vector<int> ia(reference->keypoints.size()), ib(cur.keypoints.size());
    for (size_t i = 0; i < ia.size(); ++i) ia[i] = static_cast<int>(i);
    for (size_t i = 0; i < ib.size(); ++i) ib[i] = static_cast<int>(i);
    const auto matches = matchSets(reference->descriptors, ia, cur.descriptors, ib);
    ++init_attempts;
    if (static_cast<int>(matches.size()) < config.init_min_points) {
      // Too little in common left: start again from this image.
      reference = std::move(cur);
      init_attempts = 0;
      return output(*reference, TrackingState::kInitializing);
    }
    std::vector<double> shift;
    std::vector<cv::Point2d> pa, pb;
    for (const auto& [a, b] : matches) {
      shift.push_back((reference->px[a] - cur.px[b]).norm());
      pa.emplace_back(reference->px[a].x(), reference->px[a].y());
      pb.emplace_back(cur.px[b].x(), cur.px[b].y());
    }
    if (median(shift) < config.init_min_parallax) return output(cur, TrackingState::kInitializing);
    cv::Mat mask;
    const cv::Mat e =
        cv::findEssentialMat(pa, pb, k, cv::RANSAC, 0.999, config.reprojection_px, mask);
    if (e.rows != 3 || e.cols != 3) return restartInit(std::move(cur));
    cv::Mat r, t;
    cv::recoverPose(e, pa, pb, k, r, t, mask);
    Eigen::Isometry3d b_T_a = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) b_T_a.linear()(i, j) = r.at<double>(i, j);
      b_T_a.translation()(i) = t.at<double>(i);
    }
    // Triangulate the inliers; keep those in front of both, reprojecting well.
    const Eigen::Isometry3d a_T_w = Eigen::Isometry3d::Identity();
    std::vector<std::pair<size_t, Eigen::Vector3d>> good;
    std::vector<double> angles, depths;
    for (size_t m = 0; m < matches.size(); ++m) {
      if (!mask.at<uint8_t>(static_cast<int>(m))) continue;
      const auto [a, b] = matches[m];
      Eigen::Vector3d x;
      if (!triangulate(a_T_w, b_T_a, ray(reference->px[a]), ray(cur.px[b]), &x)) continue;
      Eigen::Vector2d qa, qb;
      double za, zb;
      if (!project(a_T_w, x, &qa, &za) || !project(b_T_a, x, &qb, &zb)) continue;
      if ((qa - reference->px[a]).norm() > 2 * config.reprojection_px ||
          (qb - cur.px[b]).norm() > 2 * config.reprojection_px) {
        continue;
      }
      const Eigen::Vector3d ca = x, cb = x - b_T_a.inverse().translation();
      angles.push_back(std::acos(std::clamp(ca.normalized().dot(cb.normalized()), -1.0, 1.0)));
      depths.push_back(za);
      good.emplace_back(m, x);
    }
    if (static_cast<int>(good.size()) < config.init_min_points ||
        median(angles) < config.init_min_angle * M_PI / 180.0) {
      if (init_attempts > 30) return restartInit(std::move(cur));
      return output(cur, TrackingState::kInitializing);
    }
    // The map: both images as keyframes, the scale set by a median depth of 1.
    const double s = 1.0 / median(depths);
    clearMap();
    ++map_id;
    Keyframe k0{next_keyframe++, std::move(*reference), 0};
    reference.reset();
    Keyframe k1{next_keyframe++, std::move(cur), 0};
    k0.frame.camera_T_world = a_T_w;
    k1.frame.camera_T_world = b_T_a;
    k1.frame.camera_T_world.translation() *= s;
    for (const auto& [m, x] : good) {
      const auto [a, b] = matches[m];
      MapPoint p;
      p.position = s * x;
      p.descriptor = k1.frame.descriptors.row(b).clone();
      p.observed = {{k0.id, a}, {k1.id, b}};
      const int id = next_point++;
      points.emplace(id, std::move(p));
      k0.frame.point[a] = id;
      k1.frame.point[b] = id;
    }
    k0.points = k1.points = good.size();
    keyframes.push_back(std::move(k0));
    keyframes.push_back(std::move(k1));
    bundleAdjust();
    last = keyframes.back().frame;
    has_velocity = false;
    lost = 0;
    frames_since_keyframe = 0;
    MonoFrame out = output(last, TrackingState::kTracking);
    out.new_map = true;
    out.keyframe = true;
    return out;
  }

  MonoFrame restartInit(Frame cur) {
    reference = std::move(cur);
    init_attempts = 0;
    return output(*reference, TrackingState::kInitializing);
  }

  void clearMap() {
    keyframes.clear();
    points.clear();
  }

  // --- tracking

  // Matches the local map's points to the frame around their pixels predicted
  // from `c_T_w`; the matches go into f.point.
  // The points of the kept keyframes and of the last frame.
  std::vector<int> localPoints() const {
    std::unordered_set<int> local;
    for (const Keyframe& kf : keyframes) {
      for (int id : kf.frame.point) {
        if (id != kNone && points.count(id)) local.insert(id);
      }
    }
    for (int id : last.point) {
      if (id != kNone && points.count(id)) local.insert(id);
    }
    return std::vector<int>(local.begin(), local.end());
  }

  // Matches the local map's points to the frame by their descriptors alone
  // (when no pose predicts where they are).
  size_t searchByDescriptor(Frame* f) const {
    std::fill(f->point.begin(), f->point.end(), kNone);
    const std::vector<int> local = localPoints();
    if (local.empty() || f->descriptors.empty()) return 0;
    cv::Mat d(static_cast<int>(local.size()), f->descriptors.cols, f->descriptors.type());
    std::vector<int> rows(local.size()), all(f->keypoints.size());
    for (size_t i = 0; i < local.size(); ++i) {
      points.at(local[i]).descriptor.copyTo(d.row(static_cast<int>(i)));
      rows[i] = static_cast<int>(i);
    }
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    size_t n = 0;
    for (const auto& [a, b] : matchSets(d, rows, f->descriptors, all)) {
      f->point[b] = local[a];
      ++n;
    }
    return n;
  }

  size_t searchByProjection(Frame* f, const Eigen::Isometry3d& c_T_w, double radius) const {
    const std::vector<int> local = localPoints();
    std::vector<int> best_dist(f->keypoints.size(), std::numeric_limits<int>::max());
    std::fill(f->point.begin(), f->point.end(), kNone);
    for (int id : local) {
      const auto it = points.find(id);
      if (it == points.end()) continue;
      Eigen::Vector2d px;
      if (!project(c_T_w, it->second.position, &px)) continue;
      int best = std::numeric_limits<int>::max(), second = best, best_i = kNone, second_i = kNone;
      f->grid.near(px, radius, [&](int i) {
        if ((f->px[i] - px).squaredNorm() > radius * radius) return;
        const int d = static_cast<int>(
            cv::norm(it->second.descriptor, f->descriptors.row(i), cv::NORM_HAMMING));
        if (d < best) {
          second = best;
          second_i = best_i;
          best = d;
          best_i = i;
        } else if (d < second) {
          second = d;
          second_i = i;
        }
      });
      if (best_i == kNone || best > config.max_hamming) continue;
      // The ratio test, unless the runner-up is the same feature at another
      // pyramid level (within 2 px).
      if (second_i != kNone && best > config.ratio * second &&
          (f->px[second_i] - f->px[best_i]).norm() > 2.0) {
        continue;
      }
      if (best < best_dist[best_i]) {
        best_dist[best_i] = best;
        f->point[best_i] = id;
      }
    }
    return static_cast<size_t>(
        std::count_if(f->point.begin(), f->point.end(), [](int id) { return id != kNone; }));
  }

  // The pose that minimises the robust (Huber) reprojection error of the
  // matches, by Gauss-Newton from `c_T_w`, in rounds that leave out the matches
  // reprojecting beyond the threshold; `inlier` says which are within it. The
  // first round takes the matches `inlier` holds on entry when it is of their
  // size (RANSAC's inliers), else all.
  Eigen::Isometry3d refinePose(const std::vector<Eigen::Vector3d>& x,
                               const std::vector<Eigen::Vector2d>& u, Eigen::Isometry3d c_T_w,
                               std::vector<char>* inlier) const {
    const double th = config.reprojection_px;
    if (inlier->size() != x.size()) inlier->assign(x.size(), 1);
    for (int round = 0; round < 4; ++round) {
      for (int iteration = 0; iteration < 10; ++iteration) {
        Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
        for (size_t i = 0; i < x.size(); ++i) {
          if (!(*inlier)[i]) continue;
          const Eigen::Vector3d p = c_T_w * x[i];
          if (p.z() < 1e-6) continue;
          const double iz = 1.0 / p.z();
          const Eigen::Vector2d r(camera.fx * p.x() * iz + camera.cx - u[i].x(),
                                  camera.fy * p.y() * iz + camera.cy - u[i].y());
          Eigen::Matrix<double, 2, 3> dp;
          dp << camera.fx * iz, 0, -camera.fx * p.x() * iz * iz, 0, camera.fy * iz,
              -camera.fy * p.y() * iz * iz;
          // Perturbation on the left: p -> p + w x p + v.
          Eigen::Matrix<double, 3, 6> dx;
          dx.block<3, 3>(0, 0).setIdentity();
          dx.block<3, 3>(0, 3) << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;
          const Eigen::Matrix<double, 2, 6> j = dp * dx;
          const double e = r.norm();
          const double w = e <= th ? 1.0 : th / e;  // Huber
          h += w * j.transpose() * j;
          g += w * j.transpose() * r;
        }
        const Eigen::Matrix<double, 6, 1> step = -h.ldlt().solve(g);
        if (!step.allFinite()) break;
        Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
        const Eigen::Vector3d w = step.tail<3>();
        if (w.norm() > 1e-12)
          d.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
        d.translation() = step.head<3>();
        c_T_w = d * c_T_w;
        if (step.norm() < 1e-10) break;
      }
      // Classify every match against the pose (the outliers of a round may come back).
      for (size_t i = 0; i < x.size(); ++i) {
        Eigen::Vector2d px;
        (*inlier)[i] = project(c_T_w, x[i], &px) && (px - u[i]).norm() <= th;
      }
    }
    return c_T_w;
  }

  // The pose of a frame from its matches: refined from the prediction when
  // there is one and it keeps enough inliers, else from PnP with RANSAC; the
  // outliers' matches are dropped.
  bool solvePose(Frame* f, const Eigen::Isometry3d* guess) const {
    std::vector<Eigen::Vector3d> x;
    std::vector<Eigen::Vector2d> u;
    std::vector<int> index;
    for (size_t i = 0; i < f->point.size(); ++i) {
      if (f->point[i] == kNone) continue;
      x.push_back(points.at(f->point[i]).position);
      u.push_back(f->px[i]);
      index.push_back(static_cast<int>(i));
    }
    if (static_cast<int>(x.size()) < config.min_tracked) return false;
    std::vector<char> inlier;
    Eigen::Isometry3d c_T_w = Eigen::Isometry3d::Identity();
    auto count = [&] { return static_cast<int>(std::count(inlier.begin(), inlier.end(), 1)); };
    bool ok = false;
    if (guess) {
      c_T_w = refinePose(x, u, *guess, &inlier);
      ok = count() >= config.min_tracked && 2 * count() >= static_cast<int>(x.size());
    }
    if (!ok) {
      std::vector<cv::Point3d> object;
      std::vector<cv::Point2d> image;
      for (size_t i = 0; i < x.size(); ++i) {
        object.emplace_back(x[i].x(), x[i].y(), x[i].z());
        image.emplace_back(u[i].x(), u[i].y());
      }
      cv::Mat rvec, tvec, rm;
      std::vector<int> ransac;
      if (!cv::solvePnPRansac(object, image, k, cv::noArray(), rvec, tvec, false, 200,
                              static_cast<float>(config.reprojection_px), 0.999, ransac,
                              cv::SOLVEPNP_EPNP) ||
          static_cast<int>(ransac.size()) < config.min_tracked) {
        return false;
      }
      inlier.assign(x.size(), 0);
      for (int i : ransac) inlier[static_cast<size_t>(i)] = 1;
      cv::Rodrigues(rvec, rm);
      Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) start.linear()(i, j) = rm.at<double>(i, j);
        start.translation()(i) = tvec.at<double>(i);
      }
      c_T_w = refinePose(x, u, start, &inlier);
      if (count() < config.min_tracked) return false;
    }
    if (!c_T_w.matrix().allFinite()) return false;
    for (size_t m = 0; m < index.size(); ++m) {
      if (!inlier[m]) f->point[index[m]] = kNone;
    }
    f->camera_T_world = c_T_w;
    return true;
  }

  MonoFrame trackFrame(Frame cur) {
    const Eigen::Isometry3d guess =
        has_velocity ? velocity * last.camera_T_world : last.camera_T_world;
    size_t n = searchByProjection(&cur, guess, config.search_radius);
    bool ok = static_cast<int>(n) >= config.min_tracked && solvePose(&cur, &guess);
    if (!ok) {
      // A poor prediction: match by the descriptors alone, then search again
      // around the pose they give.
      n = searchByDescriptor(&cur);
      ok = static_cast<int>(n) >= config.min_tracked && solvePose(&cur, nullptr);
      if (ok) {
        const Eigen::Isometry3d found = cur.camera_T_world;
        n = searchByProjection(&cur, found, config.search_radius);
        ok = static_cast<int>(n) >= config.min_tracked && solvePose(&cur, &found);
      }
    }
    if (!ok) {
      if (++lost >= config.lost_frames) {
        // A new map, from this image on (its matches to the old map forgotten).
        clearMap();
        has_velocity = false;
        std::fill(cur.point.begin(), cur.point.end(), kNone);
        reference = std::move(cur);
        init_attempts = 0;
        return output(*reference, TrackingState::kLost);
      }
      return output(cur, TrackingState::kLost);
    }
    lost = 0;
    velocity = cur.camera_T_world * last.camera_T_world.inverse();
    has_velocity = true;
    for (size_t i = 0; i < cur.point.size(); ++i) {
      if (cur.point[i] != kNone)
        points.at(cur.point[i]).descriptor = cur.descriptors.row(i).clone();
    }
    const size_t tracked = static_cast<size_t>(
        std::count_if(cur.point.begin(), cur.point.end(), [](int id) { return id != kNone; }));
    ++frames_since_keyframe;
    const bool make_keyframe = tracked < config.keyframe_ratio * keyframes.back().points ||
                               frames_since_keyframe >= config.keyframe_max_gap;
    MonoFrame out;
    if (make_keyframe) {
      addKeyframe(std::move(cur));
      last = keyframes.back().frame;
      out = output(last, TrackingState::kTracking);
      out.keyframe = true;
    } else {
      last = std::move(cur);
      out = output(last, TrackingState::kTracking);
    }
    return out;
  }

  void addKeyframe(Frame cur) {
    Keyframe kf{next_keyframe++, std::move(cur), 0};
    Keyframe& prev = keyframes.back();
    // New points: the unmatched features of the last keyframe and this one.
    std::vector<int> ia, ib;
    for (size_t i = 0; i < prev.frame.point.size(); ++i) {
      if (prev.frame.point[i] == kNone) ia.push_back(static_cast<int>(i));
    }
    for (size_t i = 0; i < kf.frame.point.size(); ++i) {
      if (kf.frame.point[i] == kNone) ib.push_back(static_cast<int>(i));
    }
    const Eigen::Isometry3d& a_T_w = prev.frame.camera_T_world;
    const Eigen::Isometry3d& b_T_w = kf.frame.camera_T_world;
    const Eigen::Vector3d ca = a_T_w.inverse().translation(), cb = b_T_w.inverse().translation();
    for (const auto& [a, b] : matchSets(prev.frame.descriptors, ia, kf.frame.descriptors, ib)) {
      Eigen::Vector3d x;
      if (!triangulate(a_T_w, b_T_w, ray(prev.frame.px[a]), ray(kf.frame.px[b]), &x)) continue;
      Eigen::Vector2d qa, qb;
      if (!project(a_T_w, x, &qa) || !project(b_T_w, x, &qb)) continue;
      if ((qa - prev.frame.px[a]).norm() > config.reprojection_px ||
          (qb - kf.frame.px[b]).norm() > config.reprojection_px) {
        continue;
      }
      const double angle =
          std::acos(std::clamp((x - ca).normalized().dot((x - cb).normalized()), -1.0, 1.0));
      if (angle < config.min_point_angle * M_PI / 180.0) continue;
      MapPoint p;
      p.position = x;
      p.descriptor = kf.frame.descriptors.row(b).clone();
      p.observed = {{prev.id, a}, {kf.id, b}};
      const int id = next_point++;
      points.emplace(id, std::move(p));
      prev.frame.point[a] = id;
      kf.frame.point[b] = id;
    }
    // The tracked points are seen by this keyframe too.
    for (size_t i = 0; i < kf.frame.point.size(); ++i) {
      const int id = kf.frame.point[i];
      if (id == kNone) continue;
      auto& obs = points.at(id).observed;
      if (obs.empty() || obs.back().first != kf.id) obs.emplace_back(kf.id, static_cast<int>(i));
    }
    keyframes.push_back(std::move(kf));
    while (static_cast<int>(keyframes.size()) > config.max_keyframes) dropOldestKeyframe();
    bundleAdjust();
    for (Keyframe& k : keyframes) {
      k.points = static_cast<size_t>(std::count_if(k.frame.point.begin(), k.frame.point.end(),
                                                   [](int id) { return id != kNone; }));
    }
    frames_since_keyframe = 0;
  }

  void dropOldestKeyframe() {
    const Keyframe& old = keyframes.front();
    for (int id : old.frame.point) {
      if (id == kNone) continue;
      auto it = points.find(id);
      if (it == points.end()) continue;
      auto& obs = it->second.observed;
      obs.erase(std::remove_if(obs.begin(), obs.end(),
                               [&](const std::pair<int, int>& o) { return o.first == old.id; }),
                obs.end());
      if (obs.empty()) points.erase(it);
    }
    keyframes.pop_front();
  }

  // The local bundle adjustment: the last `window` keyframes and the points they
  // see, the two oldest of them (one with two keyframes) and the keyframes
  // before them held fixed. Observations that then reproject badly are dropped.
  void bundleAdjust() {
    if (config.ba_iterations == 0 || keyframes.size() < 2) return;
    const size_t n = keyframes.size();
    const size_t first = n > static_cast<size_t>(config.window) ? n - config.window : 0;
    const size_t fixed_until = first + (n - first >= 3 ? 2 : 1);
    std::unordered_map<int, size_t> slot;  // keyframe id -> index
    for (size_t i = 0; i < n; ++i) slot[keyframes[i].id] = i;
    std::vector<std::array<double, 7>> poses(n);  // quaternion x y z w, translation
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Quaterniond q(keyframes[i].frame.camera_T_world.linear());
      const Eigen::Vector3d& t = keyframes[i].frame.camera_T_world.translation();
      poses[i] = {q.x(), q.y(), q.z(), q.w(), t.x(), t.y(), t.z()};
    }
    std::unordered_set<int> local;
    for (size_t i = first; i < n; ++i) {
      for (int id : keyframes[i].frame.point) {
        if (id != kNone) local.insert(id);
      }
    }
    if (local.empty()) return;
    std::unordered_map<int, std::array<double, 3>> xs;
    ceres::Problem problem;
    ceres::LossFunction* loss = new ceres::HuberLoss(config.reprojection_px);
    std::unordered_set<size_t> used;
    for (int id : local) {
      const MapPoint& p = points.at(id);
      std::array<double, 3>& x = xs[id];
      x = {p.position.x(), p.position.y(), p.position.z()};
      for (const auto& [kf_id, kp] : p.observed) {
        const auto s = slot.find(kf_id);
        if (s == slot.end()) continue;
        const Eigen::Vector2d& px = keyframes[s->second].frame.px[kp];
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<Reprojection, 2, 4, 3, 3>(
                new Reprojection(px, camera.fx, camera.fy, camera.cx, camera.cy)),
            loss, poses[s->second].data(), poses[s->second].data() + 4, x.data());
        used.insert(s->second);
      }
    }
    for (size_t i : used) {
      problem.SetManifold(poses[i].data(), new ceres::EigenQuaternionManifold);
      if (i < fixed_until) {
        problem.SetParameterBlockConstant(poses[i].data());
        problem.SetParameterBlockConstant(poses[i].data() + 4);
      }
    }
    ceres::Solver::Options options;
    options.linear_solver_type = ceres::SPARSE_SCHUR;
    options.max_num_iterations = config.ba_iterations;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) return;
    for (size_t i : used) {
      if (i < fixed_until) continue;
      const auto& v = poses[i];
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.linear() = Eigen::Quaterniond(v[3], v[0], v[1], v[2]).normalized().toRotationMatrix();
      t.translation() = Eigen::Vector3d(v[4], v[5], v[6]);
      keyframes[i].frame.camera_T_world = t;
    }
    for (auto& [id, x] : xs) {
      MapPoint& p = points.at(id);
      p.position = Eigen::Vector3d(x[0], x[1], x[2]);
      // Drop the observations that reproject badly; a point seen once goes.
      auto& obs = p.observed;
      obs.erase(std::remove_if(obs.begin(), obs.end(),
                               [&](const std::pair<int, int>& o) {
                                 const auto s = slot.find(o.first);
                                 if (s == slot.end()) return false;
                                 Frame& f = keyframes[s->second].frame;
                                 Eigen::Vector2d px;
                                 const bool bad =
                                     !project(f.camera_T_world, p.position, &px) ||
                                     (px - f.px[o.second]).norm() > 2.5 * config.reprojection_px;
                                 if (bad) f.point[o.second] = kNone;
                                 return bad;
                               }),
                obs.end());
    }
    for (auto it = points.begin(); it != points.end();) {
      if (it->second.observed.size() < 2 && local.count(it->first)) {
        for (const auto& [kf_id, kp] : it->second.observed) {
          const auto s = slot.find(kf_id);
          if (s != slot.end()) keyframes[s->second].frame.point[kp] = kNone;
        }
        it = points.erase(it);
      } else {
        ++it;
      }
    }
  }

  frames::CameraModel camera;
  MonoOdometryConfig config;
  cv::Ptr<cv::ORB> orb;
  cv::Ptr<cv::CLAHE> clahe;
  cv::BFMatcher matcher{cv::NORM_HAMMING};
  cv::Mat k;

  std::optional<Frame> reference;  ///< the first image of an initialisation
  int init_attempts = 0;
  std::deque<Keyframe> keyframes;
  std::unordered_map<int, MapPoint> points;
  Frame last;                                                  ///< the last tracked frame
  Eigen::Isometry3d velocity = Eigen::Isometry3d::Identity();  ///< last motion, camera frame
  bool has_velocity = false;
  int lost = 0;
  int frames_since_keyframe = 0;
  int next_keyframe = 0, next_point = 0;
  uint32_t map_id = 0;
};

MonoOdometry::MonoOdometry(const frames::CameraModel& camera, const MonoOdometryConfig& config)
    : impl_(std::make_unique<Impl>(camera, config)) {}

MonoOdometry::~MonoOdometry() = default;

const MonoOdometryConfig& MonoOdometry::config() const { return impl_->config; }

void MonoOdometry::reset() {
  impl_->clearMap();
  impl_->reference.reset();
  impl_->has_velocity = false;
  impl_->lost = 0;
}

MonoFrame MonoOdometry::track(const frames::GrayImage& image, double stamp) {
  Frame f = impl_->detect(image, stamp);
  if (impl_->keyframes.empty()) return impl_->initialise(std::move(f));
  return impl_->trackFrame(std::move(f));
}

}  // namespace fusion
}  // namespace hull_modelling
