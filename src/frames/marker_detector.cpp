#include "hull_modelling/frames/marker_detector.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
#include <Eigen/Eigenvalues>
#include <opencv2/aruco.hpp>

namespace hull_modelling {
namespace frames {

namespace {

struct AprilTagFamily {
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const std::map<std::string, AprilTagFamily>& aprilTagFamilies() {
  static const std::map<std::string, AprilTagFamily> families = {
      {"tag36h11", {tag36h11_create, tag36h11_destroy}},
      {"tag25h9", {tag25h9_create, tag25h9_destroy}},
      {"tag16h5", {tag16h5_create, tag16h5_destroy}},
      {"tagCircle21h7", {tagCircle21h7_create, tagCircle21h7_destroy}},
      {"tagCircle49h12", {tagCircle49h12_create, tagCircle49h12_destroy}},
      {"tagStandard41h12", {tagStandard41h12_create, tagStandard41h12_destroy}},
      {"tagStandard52h13", {tagStandard52h13_create, tagStandard52h13_destroy}},
      {"tagCustom48h12", {tagCustom48h12_create, tagCustom48h12_destroy}},
  };
  return families;
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

/// OpenCV's predefined ArUco dictionaries by their enum names, upper case.
const std::map<std::string, int>& arucoDictionaries() {
  namespace a = cv::aruco;
  static const std::map<std::string, int> dictionaries = {
      {"DICT_4X4_50", a::DICT_4X4_50},
      {"DICT_4X4_100", a::DICT_4X4_100},
      {"DICT_4X4_250", a::DICT_4X4_250},
      {"DICT_4X4_1000", a::DICT_4X4_1000},
      {"DICT_5X5_50", a::DICT_5X5_50},
      {"DICT_5X5_100", a::DICT_5X5_100},
      {"DICT_5X5_250", a::DICT_5X5_250},
      {"DICT_5X5_1000", a::DICT_5X5_1000},
      {"DICT_6X6_50", a::DICT_6X6_50},
      {"DICT_6X6_100", a::DICT_6X6_100},
      {"DICT_6X6_250", a::DICT_6X6_250},
      {"DICT_6X6_1000", a::DICT_6X6_1000},
      {"DICT_7X7_50", a::DICT_7X7_50},
      {"DICT_7X7_100", a::DICT_7X7_100},
      {"DICT_7X7_250", a::DICT_7X7_250},
      {"DICT_7X7_1000", a::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", a::DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16H5", a::DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25H9", a::DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36H10", a::DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36H11", a::DICT_APRILTAG_36h11},
  };
  return dictionaries;
}

/// Bilinear value at (x, y) of the grey levels mapped by `lut`, pixel centres
/// at integers; -1 outside.
double sample(const GrayImage& im, const std::array<double, 256>& lut, double x, double y) {
  const int u = static_cast<int>(std::floor(x)), v = static_cast<int>(std::floor(y));
  if (u < 0 || v < 0 || u + 1 >= im.width || v + 1 >= im.height) return -1.0;
  const double a = x - u, b = y - v;
  const uint8_t* p = im.data.data() + static_cast<size_t>(v) * im.width + u;
  return (1 - b) * ((1 - a) * lut[p[0]] + a * lut[p[1]]) +
         b * ((1 - a) * lut[p[im.width]] + a * lut[p[im.width + 1]]);
}

struct Line {
  Eigen::Vector2d point, direction;
  double distance(const Eigen::Vector2d& p) const {
    const Eigen::Vector2d d = p - point;
    return std::abs(d.x() * direction.y() - d.y() * direction.x());
  }
};

/// Total least squares line through the points.
Line fitLine(const std::vector<Eigen::Vector2d>& points) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
  return Line{mean, eig.eigenvectors().col(1)};
}

}  // namespace

bool refineCorners(const GrayImage& image, std::array<Eigen::Vector2d, 4>* corners, double gamma) {
  const std::array<Eigen::Vector2d, 4>& c = *corners;
  // Linear intensity (0-255): the area under a profile is the bright part's
  // length only for light, not for gamma-encoded grey levels.
  std::array<double, 256> lut;
  for (int i = 0; i < 256; ++i) lut[i] = 255.0 * std::pow(i / 255.0, gamma);
  const Eigen::Vector2d centre = 0.25 * (c[0] + c[1] + c[2] + c[3]);
  std::array<Line, 4> lines;
  double shortest = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d a = c[k], b = c[(k + 1) % 4];
    const double length = (b - a).norm();
    shortest = std::min(shortest, length);
    if (length < 8.0) return false;
    const Eigen::Vector2d dir = (b - a) / length;
    Eigen::Vector2d normal(-dir.y(), dir.x());
    if ((0.5 * (a + b) - centre).dot(normal) < 0) normal = -normal;  // outwards
    // Across the side, from the black ring (one cell of the 8 across the
    // square) out into the white border (one cell): stay within a cell, as the
    // image foreshortens it (the side's distance to the centre is four cells
    // on average; the far side's are smaller).
    const double cell = std::abs((centre - a).dot(normal)) / 4.0;
    const double reach = std::clamp(0.6 * cell, 1.0, 4.0), step = 0.2;
    const int n = std::clamp(static_cast<int>(length / 2.0), 6, 40);
    const int m = static_cast<int>(std::round(reach / step));
    const int ends = std::max(2, static_cast<int>(std::round(0.5 / step)));
    std::vector<Eigen::Vector2d> points;
    std::vector<double> profile(2 * m + 1);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d base = a + (0.1 + 0.8 * i / (n - 1)) * (b - a);
      bool inside = true;
      for (int j = -m; j <= m && inside; ++j) {
        const Eigen::Vector2d q = base + j * step * normal;
        profile[j + m] = sample(image, lut, q.x(), q.y());
        inside = profile[j + m] >= 0;
      }
      if (!inside) continue;
      // The edge where the area under the normalised profile says: for a step
      // sampled by pixel areas (and bilinear interpolation between them) or
      // blurred symmetrically, the bright part's length is the integral.
      double dark = 0.0, bright = 0.0;
      for (int j = 0; j < ends; ++j) {
        dark += profile[j] / ends;
        bright += profile[2 * m - j] / ends;
      }
      if (bright - dark < 20.0) continue;  // no clean edge here
      // Both ends on a plateau, or the profile reached another edge.
      const double flat = 0.1 * (bright - dark);
      if (std::abs(profile[0] - profile[ends]) > flat ||
          std::abs(profile[2 * m] - profile[2 * m - ends]) > flat) {
        continue;
      }
      double area = 0.0;
      for (int j = 0; j < 2 * m; ++j) {
        area += 0.5 * step * ((profile[j] - dark) + (profile[j + 1] - dark)) / (bright - dark);
      }
      const double offset = m * step - area;
      if (std::abs(offset) > reach - 0.5) continue;
      points.push_back(base + offset * normal);
    }
    if (points.size() < 4) return false;
    lines[k] = fitLine(points);
    // Once more without the points off the line (a data cell or the plate's
    // own border reached by the profile).
    std::vector<double> residuals;
    for (const auto& p : points) residuals.push_back(lines[k].distance(p));
    std::vector<double> sorted = residuals;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double keep = std::max(0.15, 3.0 * sorted[sorted.size() / 2]);
    std::vector<Eigen::Vector2d> inliers;
    for (size_t i = 0; i < points.size(); ++i) {
      if (residuals[i] <= keep) inliers.push_back(points[i]);
    }
    if (inliers.size() < 4) return false;
    lines[k] = fitLine(inliers);
  }
  std::array<Eigen::Vector2d, 4> refined;
  const double limit = std::max(1.0, 0.05 * shortest);
  for (int k = 0; k < 4; ++k) {
    // Corner k joins side k-1 (from corner k-1) and side k.
    const Line& p = lines[(k + 3) % 4];
    const Line& q = lines[k];
    Eigen::Matrix2d a;
    a << p.direction, -q.direction;
    if (std::abs(a.determinant()) < 1e-6) return false;
    const Eigen::Vector2d st = a.inverse() * (q.point - p.point);
    refined[k] = p.point + st[0] * p.direction;
    if (!((refined[k] - c[k]).norm() <= limit)) return false;
  }
  *corners = refined;
  return true;
}

bool isAprilTagFamily(const std::string& family) {
  if (aprilTagFamilies().count(family)) return true;
  if (arucoDictionaries().count(upper(family))) return false;
  std::string known;
  for (const auto& f : aprilTagFamilies()) known += f.first + " ";
  throw std::invalid_argument("unknown marker family '" + family + "' (AprilTag: " + known +
                              "or an OpenCV ArUco dictionary such as DICT_4X4_50)");
}

std::string DetectorConfig::check() const {
  if (families.empty()) return "no marker family to detect";
  for (const std::string& f : families) {
    try {
      isAprilTagFamily(f);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
  }
  if (!(decimation >= 1.0)) return "decimation must be >= 1";
  if (!(blur >= 0.0)) return "blur must be >= 0";
  if (!(sharpening >= 0.0)) return "sharpening must be >= 0";
  if (max_hamming < 0 || max_hamming > 3) return "max_hamming must be 0 to 3";
  if (threads < 1) return "threads must be >= 1";
  if (min_contrast < 0 || min_contrast > 255) return "min_contrast must be 0 to 255";
  if (!(gamma > 0 && gamma <= 5)) return "gamma must be in (0, 5]";
  return "";
}

struct MarkerDetector::Impl {
  DetectorConfig config;
  apriltag_detector_t* detector = nullptr;
  std::vector<std::pair<apriltag_family_t*, void (*)(apriltag_family_t*)>> tag_families;
  std::vector<std::pair<std::string, cv::Ptr<cv::aruco::Dictionary>>> dictionaries;
  cv::Ptr<cv::aruco::DetectorParameters> aruco_parameters;

  ~Impl() {
    if (detector) apriltag_detector_destroy(detector);
    for (auto& f : tag_families) f.second(f.first);
  }
};

MarkerDetector::MarkerDetector(const DetectorConfig& config) : impl_(std::make_unique<Impl>()) {
  const std::string problem = config.check();
  if (!problem.empty()) throw std::invalid_argument("marker detector: " + problem);
  impl_->config = config;
  for (const std::string& name : config.families) {
    if (isAprilTagFamily(name)) {
      if (!impl_->detector) {
        impl_->detector = apriltag_detector_create();
        impl_->detector->quad_decimate = static_cast<float>(config.decimation);
        impl_->detector->quad_sigma = static_cast<float>(config.blur);
        impl_->detector->refine_edges = config.refine_edges;
        impl_->detector->decode_sharpening = config.sharpening;
        impl_->detector->nthreads = config.threads;
        impl_->detector->qtp.min_white_black_diff = config.min_contrast;
      }
      const AprilTagFamily& f = aprilTagFamilies().at(name);
      apriltag_family_t* family = f.create();
      impl_->tag_families.emplace_back(family, f.destroy);
      apriltag_detector_add_family_bits(impl_->detector, family, config.max_hamming);
    } else {
      impl_->dictionaries.emplace_back(
          name, cv::aruco::getPredefinedDictionary(arucoDictionaries().at(upper(name))));
    }
  }
  if (!impl_->dictionaries.empty()) {
    impl_->aruco_parameters = cv::aruco::DetectorParameters::create();
    impl_->aruco_parameters->cornerRefinementMethod =
        config.refine_edges ? cv::aruco::CORNER_REFINE_SUBPIX : cv::aruco::CORNER_REFINE_NONE;
  }
}

MarkerDetector::~MarkerDetector() = default;

const DetectorConfig& MarkerDetector::config() const { return impl_->config; }

std::vector<MarkerDetection> MarkerDetector::detect(const GrayImage& image) {
  std::vector<MarkerDetection> found;
  if (image.width <= 0 || image.height <= 0 ||
      image.data.size() < static_cast<size_t>(image.width) * image.height) {
    throw std::invalid_argument("marker detector: empty or truncated image");
  }
  if (impl_->detector) {
    image_u8_t im{image.width, image.height, image.width, const_cast<uint8_t*>(image.data.data())};
    zarray_t* detections = apriltag_detector_detect(impl_->detector, &im);
    for (int i = 0; i < zarray_size(detections); ++i) {
      apriltag_detection_t* det = nullptr;
      zarray_get(detections, i, &det);
      if (det->decision_margin < impl_->config.min_decision_margin) continue;
      MarkerDetection d;
      d.family = det->family->name;
      d.id = det->id;
      d.hamming = det->hamming;
      d.decision_margin = det->decision_margin;
      // libapriltag puts pixel centres at +0.5; ROS and OpenCV at integers.
      for (int k = 0; k < 4; ++k) {
        d.corners[k] = Eigen::Vector2d(det->p[k][0], det->p[k][1]).array() - 0.5;
      }
      found.push_back(d);
    }
    apriltag_detections_destroy(detections);
  }
  if (!impl_->dictionaries.empty()) {
    const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data.data()));
    for (const auto& [name, dictionary] : impl_->dictionaries) {
      std::vector<std::vector<cv::Point2f>> corners;
      std::vector<int> ids;
      cv::aruco::detectMarkers(mat, dictionary, corners, ids, impl_->aruco_parameters);
      for (size_t i = 0; i < ids.size(); ++i) {
        MarkerDetection d;
        d.family = name;
        d.id = ids[i];
        // ArUco: top left, top right, bottom right, bottom left.
        for (int k = 0; k < 4; ++k) {
          const cv::Point2f& p = corners[i][3 - k];
          d.corners[k] = Eigen::Vector2d(p.x, p.y);
        }
        found.push_back(d);
      }
    }
  }
  if (impl_->config.corner_refinement) {
    for (MarkerDetection& d : found) refineCorners(image, &d.corners, impl_->config.gamma);
  }
  return found;
}

}  // namespace frames
}  // namespace hull_modelling
