// Fusion of a rendered RGB-D sequence (livingroom_micro, in ../shared/data) with
// its camera poses: depth of frames held out of the integration must lie on the mesh.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/mesher.h"
#include "test_support.h"

namespace hull_modelling {
namespace tsdf {
namespace {

// Open3D's PrimeSenseDefault intrinsics (see the data README), depth in mm.
constexpr double kFx = 525.0, kFy = 525.0, kCx = 319.5, kCy = 239.5;

// Redwood .log: per frame a line "i i i+1" and the 4x4 camera-to-world matrix.
std::vector<Eigen::Isometry3d> readRedwoodLog(const std::string& path) {
  std::ifstream in(path);
  std::vector<Eigen::Isometry3d> poses;
  std::string header;
  while (std::getline(in, header)) {
    if (header.find_first_not_of(" \t\r") == std::string::npos) continue;
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) in >> m(r, c);
    }
    if (!in) break;
    in.ignore(1 << 20, '\n');
    Eigen::Isometry3d pose;
    pose.matrix() = m;
    poses.push_back(pose);
  }
  return poses;
}

// Back-projected depth of one frame (camera frame), every `step`-th pixel.
std::vector<Eigen::Vector3f> depthPoints(const std::string& png, int step) {
  const cv::Mat depth = cv::imread(png, cv::IMREAD_ANYDEPTH);
  std::vector<Eigen::Vector3f> points;
  if (depth.empty() || depth.type() != CV_16UC1) return points;
  for (int v = 0; v < depth.rows; v += step) {
    for (int u = 0; u < depth.cols; u += step) {
      const uint16_t mm = depth.at<uint16_t>(v, u);
      if (mm == 0) continue;
      const double z = mm * 1e-3;
      points.emplace_back((u - kCx) * z / kFx, (v - kCy) * z / kFy, z);
    }
  }
  return points;
}

std::string framePath(size_t i) {
  char name[32];
  std::snprintf(name, sizeof(name), "depth/%05zu.png", i);
  return test::dataPath("livingroom_micro/" + std::string(name));
}

TEST(Livingroom, HeldOutDepthLiesOnTheFusedMesh) {
  HULL_REQUIRE_DATA(test::dataPath("livingroom_micro/trajectory.log"));
  const std::vector<Eigen::Isometry3d> poses =
      readRedwoodLog(test::dataPath("livingroom_micro/trajectory.log"));
  ASSERT_EQ(poses.size(), 211u);

  TsdfLayer layer(0.02f, 16);
  IntegratorConfig config;
  config.robot_radius = 0.1f;  // a hand-held camera: nothing of the robot in view
  config.height_threshold = -1e9f;
  config.max_range = 4.0f;
  TsdfIntegrator integrator(&layer, config);
  const auto held_out = [](size_t i) { return i % 10 == 5; };
  size_t integrated_frames = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (held_out(i)) continue;
    const std::vector<Eigen::Vector3f> points = depthPoints(framePath(i), 3);
    ASSERT_GT(points.size(), 20000u) << framePath(i);
    integrator.integrate(poses[i].cast<float>(), points);
    ++integrated_frames;
  }
  EXPECT_EQ(integrated_frames, 190u);

  MesherConfig mesher_config;
  mesher_config.colour_mode = MeshColourMode::kNone;
  MeshIntegrator mesher(&layer, mesher_config);
  mesher.update(false);
  const common::TriangleMesh mesh = mesher.combinedMesh();
  ASSERT_GT(mesh.triangles.size(), 50000u);
  mesh::ClosestPointQuery query(mesh);

  size_t total = 0, within = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!held_out(i)) continue;
    std::vector<Eigen::Vector3f> points = depthPoints(framePath(i), 4);
    for (auto& p : points) p = (poses[i] * p.cast<double>()).cast<float>();
    const std::vector<double> d = query.distances(points, 0.5);
    for (double x : d) within += x <= 0.02 ? 1 : 0;
    total += d.size();
  }
  ASSERT_GT(total, 21u * 15000u);
  const double fraction = static_cast<double>(within) / total;
  RecordProperty("held_out_within_2cm", std::to_string(fraction));
  EXPECT_GE(fraction, 0.95) << within << " of " << total << " held-out depth points within 2 cm";
}

}  // namespace
}  // namespace tsdf
}  // namespace hull_modelling
