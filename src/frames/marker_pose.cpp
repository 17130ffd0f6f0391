#include "hull_modelling/frames/marker_pose.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <opencv2/calib3d.hpp>

#include "perturbation.h"

namespace hull_modelling {
namespace frames {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using detail::Vector6d;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

/// Corner k of a tag of side s in its own frame, in the order of MarkerDetection.
Eigen::Vector3d tagCorner(double s, int k) {
  static const double sx[4] = {-1, 1, 1, -1}, sy[4] = {1, 1, -1, -1};
  return Eigen::Vector3d(0.5 * s * sx[k], 0.5 * s * sy[k], 0.0);
}

double angleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

struct Correspondences {
  std::vector<Eigen::Vector3d> hull;   ///< corners in `hull`
  std::vector<Eigen::Vector2d> image;  ///< undistorted image points
};

/// Sum of squared reprojection errors (px^2) of camera_T_hull; J^T J and J^T r
/// for the perturbation (dt, dphi) when asked. Infinite when a corner is behind.
double evaluate(const Correspondences& c, const CameraModel& cam, const Eigen::Isometry3d& T,
                Matrix6d* jtj = nullptr, Vector6d* jtr = nullptr) {
  if (jtj) jtj->setZero();
  if (jtr) jtr->setZero();
  double sse = 0.0;
  for (size_t i = 0; i < c.hull.size(); ++i) {
    const Eigen::Vector3d rp = T.linear() * c.hull[i];
    const Eigen::Vector3d p = rp + T.translation();
    if (!(p.z() > 1e-6)) return std::numeric_limits<double>::infinity();
    const Eigen::Vector2d r = cam.project(p) - c.image[i];
    sse += r.squaredNorm();
    if (!jtj) continue;
    Eigen::Matrix<double, 2, 3> dproj;
    const double iz = 1.0 / p.z();
    dproj << cam.fx * iz, 0, -cam.fx * p.x() * iz * iz, 0, cam.fy * iz, -cam.fy * p.y() * iz * iz;
    Eigen::Matrix<double, 2, 6> j;
    j.leftCols<3>() = dproj;
    j.rightCols<3>() = -dproj * skew(rp);
    *jtj += j.transpose() * j;
    *jtr += j.transpose() * r;
  }
  return sse;
}

/// Levenberg-Marquardt on the reprojection error from `T`.
double refine(const Correspondences& c, const CameraModel& cam, int iterations,
              Eigen::Isometry3d* T) {
  Matrix6d jtj;
  Vector6d jtr;
  double sse = evaluate(c, cam, *T, &jtj, &jtr);
  double lambda = 1e-4;
  for (int it = 0; it < iterations && std::isfinite(sse); ++it) {
    Matrix6d a = jtj;
    a.diagonal() += lambda * jtj.diagonal().cwiseMax(1e-9);
    const Vector6d delta = -a.ldlt().solve(jtr);
    if (!delta.allFinite()) break;
    const Eigen::Isometry3d candidate = detail::perturb(*T, delta);
    Matrix6d jtj2;
    Vector6d jtr2;
    const double sse2 = evaluate(c, cam, candidate, &jtj2, &jtr2);
    if (sse2 <= sse) {
      const bool converged = sse - sse2 < 1e-12 * std::max(1.0, sse) && delta.norm() < 1e-10;
      *T = candidate;
      sse = sse2;
      jtj = jtj2;
      jtr = jtr2;
      lambda = std::max(1e-9, lambda * 0.3);
      if (converged) break;
    } else {
      lambda *= 10.0;
      if (lambda > 1e6) break;
    }
  }
  // Re-orthonormalise after the accumulated updates.
  T->linear() = Eigen::Quaterniond(T->linear()).normalized().toRotationMatrix();
  return sse;
}

/// Both IPPE solutions camera_T_tag of one square marker.
std::vector<Eigen::Isometry3d> ippe(const std::array<Eigen::Vector2d, 4>& image, double size,
                                    const CameraModel& cam) {
  std::vector<cv::Point3d> object(4);
  std::vector<cv::Point2d> points(4);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d p = tagCorner(size, k);
    object[k] = cv::Point3d(p.x(), p.y(), p.z());
    points[k] = cv::Point2d(image[k].x(), image[k].y());
  }
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<Eigen::Isometry3d> out;
  try {
    cv::solvePnPGeneric(object, points, K, cv::noArray(), rvecs, tvecs, false,
                        cv::SOLVEPNP_IPPE_SQUARE);
  } catch (const cv::Exception&) {
    return out;
  }
  for (size_t i = 0; i < rvecs.size(); ++i) {
    cv::Mat r;
    cv::Rodrigues(rvecs[i], r);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) T.linear()(a, b) = r.at<double>(a, b);
      T.translation()[a] = tvecs[i].at<double>(a);
    }
    if (T.matrix().allFinite()) out.push_back(T);
  }
  return out;
}

double shortestSide(const std::array<Eigen::Vector2d, 4>& c) {
  double s = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) s = std::min(s, (c[k] - c[(k + 1) % 4]).norm());
  return s;
}

}  // namespace

Eigen::Isometry3d referenceTagPose() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  // Columns: the tag's x, y, z in `hull`.
  t.linear() << 1, 0, 0,  //
      0, 0, 1,            //
      0, -1, 0;
  return t;
}

Eigen::Isometry3d tagPoseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix() *
               referenceTagPose().linear();
  t.translation() = xyz;
  return t;
}

const MarkerSpec* MarkerBundle::find(const std::string& family, int id) const {
  for (const MarkerSpec& m : markers) {
    if (m.id == id && m.family == family) return &m;
  }
  return nullptr;
}

std::string MarkerBundle::check() const {
  if (markers.empty()) return "the bundle has no marker (the reference marker is needed)";
  std::set<std::pair<std::string, int>> seen;
  for (const MarkerSpec& m : markers) {
    const std::string name = m.family + " id " + std::to_string(m.id);
    if (!(m.size > 0 && std::isfinite(m.size))) return name + ": size must be positive";
    if (m.id < 0) return name + ": id must be >= 0";
    if (!m.hull_T_tag.matrix().allFinite()) return name + ": pose is not finite";
    if (!seen.insert({m.family, m.id}).second) return name + " is listed twice";
    try {
      isAprilTagFamily(m.family);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
  }
  return "";
}

std::vector<std::string> MarkerBundle::families() const {
  std::vector<std::string> out;
  for (const MarkerSpec& m : markers) {
    if (std::find(out.begin(), out.end(), m.family) == out.end()) out.push_back(m.family);
  }
  return out;
}

std::string PoseConfig::check() const {
  if (!(max_reprojection_error > 0)) return "max_reprojection_error must be positive";
  if (!(max_ambiguity > 0 && max_ambiguity <= 1)) return "max_ambiguity must be in (0, 1]";
  if (!(ambiguity_angle >= 0)) return "ambiguity_angle must be >= 0";
  if (!(corner_sigma > 0)) return "corner_sigma must be positive";
  if (!(min_side >= 0)) return "min_side must be >= 0";
  if (!(max_position_sigma > 0)) return "max_position_sigma must be positive";
  if (iterations < 1) return "iterations must be positive";
  return "";
}

BundlePose estimateBundlePose(const std::vector<MarkerDetection>& detections,
                              const CameraModel& camera, const MarkerBundle& bundle,
                              const PoseConfig& config) {
  BundlePose result;
  Correspondences all;
  struct Seen {
    const MarkerSpec* spec;
    std::array<Eigen::Vector2d, 4> image;
    double side;
  };
  std::vector<Seen> seen;
  std::set<std::pair<std::string, int>> ids;
  for (size_t i = 0; i < detections.size(); ++i) {
    const MarkerDetection& d = detections[i];
    const MarkerSpec* spec = bundle.find(d.family, d.id);
    if (!spec) continue;
    const double side = shortestSide(d.corners);
    if (side < config.min_side) continue;
    // A marker seen twice in one image is a false detection of one of them.
    if (!ids.insert({d.family, d.id}).second) {
      result.reason = d.family + " id " + std::to_string(d.id) + " detected twice";
      return result;
    }
    const std::vector<Eigen::Vector2d> raw(d.corners.begin(), d.corners.end());
    const std::vector<Eigen::Vector2d> undistorted = camera.undistort(raw);
    Seen s{spec, {}, side};
    for (int k = 0; k < 4; ++k) {
      s.image[k] = undistorted[k];
      all.hull.push_back(spec->hull_T_tag * tagCorner(spec->size, k));
      all.image.push_back(undistorted[k]);
    }
    seen.push_back(s);
    result.used.push_back(i);
  }
  result.markers = static_cast<int>(seen.size());
  if (seen.empty()) {
    result.reason = "no marker of the bundle in view";
    return result;
  }

  struct Candidate {
    Eigen::Isometry3d T;
    double rms;
  };
  std::vector<Candidate> candidates;
  const double n = static_cast<double>(all.hull.size());
  for (const Seen& s : seen) {
    for (const Eigen::Isometry3d& camera_T_tag : ippe(s.image, s.spec->size, camera)) {
      Eigen::Isometry3d T = camera_T_tag * s.spec->hull_T_tag.inverse();
      const double sse = refine(all, camera, config.iterations, &T);
      if (std::isfinite(sse)) candidates.push_back({T, std::sqrt(sse / n)});
    }
  }
  if (candidates.empty()) {
    result.reason = "no pose fits the corners";
    return result;
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.rms < b.rms; });
  const Candidate& best = candidates.front();
  result.camera_T_hull = best.T;
  result.reprojection_error = best.rms;
  for (size_t i = 1; i < candidates.size(); ++i) {
    if (angleBetween(candidates[i].T.linear(), best.T.linear()) > config.ambiguity_angle) {
      result.ambiguity = std::max(best.rms, config.corner_sigma) / candidates[i].rms;
      break;
    }
  }

  // The nearest marker used: distance and incidence of the line of sight.
  result.distance = std::numeric_limits<double>::infinity();
  for (const Seen& s : seen) {
    const Eigen::Isometry3d camera_T_tag = best.T * s.spec->hull_T_tag;
    const Eigen::Vector3d p = camera_T_tag.translation();
    if (p.norm() < result.distance) {
      result.distance = p.norm();
      const Eigen::Vector3d normal = camera_T_tag.linear().col(2);
      result.incidence = std::acos(std::min(1.0, std::abs(normal.dot(p.normalized()))));
    }
  }

  Matrix6d jtj;
  Vector6d jtr;
  evaluate(all, camera, best.T, &jtj, &jtr);
  const double sigma = std::max(best.rms, config.corner_sigma);
  result.information = jtj / (sigma * sigma);
  {
    // The camera's position in `hull`, -R^T t, as a function of the perturbation.
    const Eigen::Matrix<double, 3, 6> jp = detail::numericJacobian<3>([&](const Vector6d& d) {
      const Eigen::Isometry3d t = detail::perturb(best.T, d);
      return Eigen::Vector3d(-(t.linear().transpose() * t.translation()));
    });
    const Eigen::FullPivLU<Matrix6d> lu(result.information);
    const Eigen::Matrix3d cov = lu.isInvertible()
                                    ? Eigen::Matrix3d(jp * lu.inverse() * jp.transpose())
                                    : Eigen::Matrix3d::Identity() * 1e6;
    result.position_sigma = std::sqrt(std::max(
        0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues().maxCoeff()));
  }

  char text[160];
  if (best.rms > config.max_reprojection_error) {
    std::snprintf(text, sizeof(text), "reprojection error %.2f px above %.2f px", best.rms,
                  config.max_reprojection_error);
    result.reason = text;
  } else if (result.ambiguity > config.max_ambiguity) {
    std::snprintf(text, sizeof(text),
                  "ambiguous: the second solution fits almost as well (ratio %.2f above %.2f)",
                  result.ambiguity, config.max_ambiguity);
    result.reason = text;
  } else if (!(result.position_sigma <= config.max_position_sigma)) {
    std::snprintf(text, sizeof(text),
                  "ill-conditioned: the camera's position is uncertain by %.3f m (above %.3f m)",
                  result.position_sigma, config.max_position_sigma);
    result.reason = text;
  } else {
    result.valid = true;
  }
  return result;
}

}  // namespace frames
}  // namespace hull_modelling
