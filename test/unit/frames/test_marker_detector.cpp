#include <fstream>
#include <sstream>

#include <apriltag/common/image_u8.h>
#include <apriltag/common/pjpeg.h>
#include <gtest/gtest.h>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "frames_test_support.h"
#include "hull_modelling/frames/marker_detector.h"
#include "test_support.h"

using namespace hull_modelling;
using namespace hull_modelling::frames;

namespace {

frames::GrayImage fromMat(const cv::Mat& m) {
  frames::GrayImage g;
  g.width = m.cols;
  g.height = m.rows;
  g.data.assign(m.data, m.data + m.total());
  return g;
}

// The grey image of a JPEG as libapriltag's own test decodes it (its pjpeg
// decoder: the listed corners were made with it, and other decoders differ by
// a grey level here and there).
bool readJpeg(const std::string& path, frames::GrayImage* out) {
  int error = 0;
  pjpeg_t* jpeg = pjpeg_create_from_file(path.c_str(), 0, &error);
  if (jpeg == nullptr || error) return false;
  image_u8_t* im = pjpeg_to_u8_baseline(jpeg);
  out->width = im->width;
  out->height = im->height;
  out->data.resize(static_cast<size_t>(im->width) * im->height);
  for (int v = 0; v < im->height; ++v) {
    std::copy(im->buf + v * im->stride, im->buf + v * im->stride + im->width,
              out->data.begin() + static_cast<size_t>(v) * im->width);
  }
  image_u8_destroy(im);
  pjpeg_destroy(jpeg);
  return true;
}

struct Expected {
  int id;
  std::array<Eigen::Vector2d, 4> corners;
};

// Lines "id, (x0 y0), (x1 y1), (x2 y2), (x3 y3)".
std::vector<Expected> readExpected(const std::string& path) {
  std::vector<Expected> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    for (char& c : line) {
      if (c == ',' || c == '(' || c == ')') c = ' ';
    }
    std::istringstream s(line);
    Expected e;
    if (!(s >> e.id)) continue;
    for (auto& c : e.corners) s >> c.x() >> c.y();
    if (s) out.push_back(e);
  }
  return out;
}

}  // namespace

// libapriltag's own test settings on the real photographs: every listed tag is
// found, with its corners within 0.1 px once our half-pixel shift is undone for
// all but two (Debian's libapriltag 3.3 puts a corner of two tags 0.106 and
// 0.14 px from the listed ones, made with a newer libapriltag), all within 0.15 px.
TEST(MarkerDetector, RealPhotographsMatchTheListedCorners) {
  const std::string dir = test::dataPath("apriltag");
  if (!test::fileExists(dir + "/README.md")) {
    GTEST_SKIP() << "shared recordings not found at " << dir;
  }
  DetectorConfig config;
  config.decimation = 1.0;
  config.refine_edges = false;
  config.corner_refinement = false;
  config.min_contrast = 5;  // libapriltag's default
  MarkerDetector detector(config);
  size_t total = 0, within = 0;
  for (const char* name :
       {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"}) {
    frames::GrayImage image;
    ASSERT_TRUE(readJpeg(dir + "/" + name + ".jpg", &image)) << name;
    const std::vector<Expected> expected = readExpected(dir + "/" + name + ".txt");
    ASSERT_FALSE(expected.empty()) << name;
    const std::vector<MarkerDetection> found = detector.detect(image);
    EXPECT_EQ(found.size(), expected.size()) << name;
    for (const Expected& e : expected) {
      double best = std::numeric_limits<double>::infinity();
      for (const MarkerDetection& d : found) {
        if (d.id != e.id || d.family != "tag36h11") continue;
        double worst = 0.0;
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d libapriltag = d.corners[k].array() + 0.5;
          worst = std::max(worst, (libapriltag - e.corners[k]).cwiseAbs().maxCoeff());
        }
        best = std::min(best, worst);
      }
      EXPECT_LT(best, 0.15) << name << ": tag at " << e.corners[0].transpose();
      if (best < 0.1) ++within;
      ++total;
    }
  }
  EXPECT_EQ(total, 47u);
  EXPECT_GE(within, 45u);
}

// The ROS/OpenCV convention (pixel centres at integers) for both back ends: the
// corners of a tag drawn on the pixel grid are where the grid puts them.
TEST(MarkerDetector, CornersFollowThePixelCentreConvention) {
  const CameraModel camera = test::pinhole(320, 240, 300.0);
  // A frontal tag whose black square spans exactly 80 px from pixel edge 100.0.
  const double f = camera.fx, side = 0.4, depth = f * side / 80.0;
  MarkerSpec m;
  m.hull_T_tag = Eigen::Isometry3d::Identity();
  // Tag centre at pixel (139.5, 109.5): the square spans u in [99.5, 179.5].
  Eigen::Isometry3d hull_T_camera = Eigen::Isometry3d::Identity();
  hull_T_camera.translation() =
      Eigen::Vector3d(-(139.5 - camera.cx) * depth / f, -(109.5 - camera.cy) * depth / f, -depth);
  const GrayImage image = test::renderMarkers({m}, camera, hull_T_camera, 0.0, 4);
  MarkerDetector detector(DetectorConfig{});
  const std::vector<MarkerDetection> found = detector.detect(image);
  ASSERT_EQ(found.size(), 1u);
  const Eigen::Vector2d expected[4] = {{99.5, 149.5}, {179.5, 149.5}, {179.5, 69.5}, {99.5, 69.5}};
  for (int k = 0; k < 4; ++k) {
    EXPECT_LT((found[0].corners[k] - expected[k]).norm(), 0.1)
        << "apriltag corner " << k << " at " << found[0].corners[k].transpose();
  }

  // ArUco: a 4x4 marker drawn 60 px wide with its top left pixel at (40, 30).
  cv::Mat canvas(240, 320, CV_8UC1, cv::Scalar(255));
  cv::Mat marker;
  cv::aruco::drawMarker(cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), 7, 60, marker);
  marker.copyTo(canvas(cv::Rect(40, 30, 60, 60)));
  cv::GaussianBlur(canvas, canvas, cv::Size(3, 3), 0.6);
  DetectorConfig aruco;
  aruco.families = {"DICT_4X4_50"};
  aruco.gamma = 1.0;  // drawn and blurred in grey levels, not in light
  MarkerDetector aruco_detector(aruco);
  const std::vector<MarkerDetection> a = aruco_detector.detect(fromMat(canvas));
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(a[0].id, 7);
  EXPECT_EQ(a[0].family, "DICT_4X4_50");
  // Bottom left, bottom right, top right, top left.
  const Eigen::Vector2d e[4] = {{39.5, 89.5}, {99.5, 89.5}, {99.5, 29.5}, {39.5, 29.5}};
  for (int k = 0; k < 4; ++k) {
    EXPECT_LT((a[0].corners[k] - e[k]).norm(), 0.25)
        << "aruco corner " << k << " at " << a[0].corners[k].transpose();
  }
}

TEST(MarkerDetector, RejectsUnknownFamiliesAndBadParameters) {
  EXPECT_THROW(isAprilTagFamily("tag99h1"), std::invalid_argument);
  EXPECT_TRUE(isAprilTagFamily("tag25h9"));
  EXPECT_FALSE(isAprilTagFamily("dict_6x6_250"));
  DetectorConfig c;
  c.families = {"nope"};
  EXPECT_THROW(MarkerDetector{c}, std::invalid_argument);
  c = DetectorConfig();
  c.decimation = 0.5;
  EXPECT_NE(c.check(), "");
  c = DetectorConfig();
  c.threads = 0;
  EXPECT_NE(c.check(), "");
  MarkerDetector d{DetectorConfig()};
  GrayImage empty;
  EXPECT_THROW(d.detect(empty), std::invalid_argument);
}

TEST(ToGray, ConvertsEveryEncodingAndRejectsBadBuffers) {
  // One row of two pixels: red and white, with 2 bytes of padding per row.
  const std::vector<uint8_t> rgb = {255, 0, 0, 255, 255, 255, 9, 9};
  GrayImage g = toGray(2, 1, "rgb8", 8, rgb.data(), rgb.size());
  EXPECT_EQ(g.data[0], 76);  // 0.299 * 255
  EXPECT_EQ(g.data[1], 255);
  const std::vector<uint8_t> bgr = {0, 0, 255, 255, 255, 255};
  g = toGray(2, 1, "bgr8", 6, bgr.data(), bgr.size());
  EXPECT_EQ(g.data[0], 76);
  const std::vector<uint8_t> mono16 = {0x34, 0x12, 0xff, 0xab};  // little endian
  g = toGray(2, 1, "mono16", 4, mono16.data(), mono16.size());
  EXPECT_EQ(g.data[0], 0x12);
  EXPECT_EQ(g.data[1], 0xab);
  g = toGray(2, 1, "mono16", 4, mono16.data(), mono16.size(), true);
  EXPECT_EQ(g.data[0], 0x34);
  const std::vector<uint8_t> mono = {1, 2, 3, 4};
  g = toGray(2, 2, "mono8", 2, mono.data(), mono.size());
  EXPECT_EQ(g.data, mono);
  EXPECT_THROW(toGray(2, 2, "yuv422", 4, mono.data(), mono.size()), std::invalid_argument);
  EXPECT_THROW(toGray(2, 3, "mono8", 2, mono.data(), mono.size()), std::invalid_argument);
  EXPECT_THROW(toGray(3, 2, "mono8", 2, mono.data(), mono.size()), std::invalid_argument);
  EXPECT_THROW(toGray(0, 2, "mono8", 2, mono.data(), mono.size()), std::invalid_argument);
}

TEST(CameraModel, ReadsCameraInfoAndUndistorts) {
  const double k[9] = {400, 0, 320, 0, 400, 240, 0, 0, 1};
  EXPECT_EQ(CameraModel::fromCameraInfo(640, 480, "plumb_bob", {0, 0, 0, 0, 0}, k).model,
            DistortionModel::kNone);
  EXPECT_EQ(CameraModel::fromCameraInfo(640, 480, "", {}, k).model, DistortionModel::kNone);
  EXPECT_THROW(CameraModel::fromCameraInfo(640, 480, "plumb_bob", {0.1, 0.2}, k),
               std::invalid_argument);
  EXPECT_THROW(CameraModel::fromCameraInfo(640, 480, "equidistant", {0.1}, k),
               std::invalid_argument);
  EXPECT_THROW(CameraModel::fromCameraInfo(640, 480, "kannala", {0.1, 0, 0, 0}, k),
               std::invalid_argument);
  const double bad_k[9] = {0, 0, 320, 0, 0, 240, 0, 0, 1};
  EXPECT_THROW(CameraModel::fromCameraInfo(640, 480, "plumb_bob", {}, bad_k),
               std::invalid_argument);
  // Distort a known ideal point with OpenCV's model and undistort it back.
  for (const std::string model : {"plumb_bob", "equidistant"}) {
    const std::vector<double> d = model == "plumb_bob"
                                      ? std::vector<double>{-0.25, 0.08, 0.001, -0.002, 0.0}
                                      : std::vector<double>{0.05, -0.01, 0.002, 0.0};
    const CameraModel c = CameraModel::fromCameraInfo(640, 480, model, d, k);
    const std::vector<cv::Point3d> object = {{0.3, -0.2, 1.0}};
    std::vector<cv::Point2d> image;
    const cv::Matx33d K(400, 0, 320, 0, 400, 240, 0, 0, 1);
    if (model == "plumb_bob") {
      cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, d, image);
    } else {
      cv::fisheye::projectPoints(object, image, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K,
                                 cv::Vec4d(d[0], d[1], d[2], d[3]));
    }
    const std::vector<Eigen::Vector2d> ideal = c.undistort({{image[0].x, image[0].y}});
    EXPECT_NEAR(ideal[0].x(), 320 + 400 * 0.3, 1e-3) << model;
    EXPECT_NEAR(ideal[0].y(), 240 - 400 * 0.2, 1e-3) << model;
  }
}
