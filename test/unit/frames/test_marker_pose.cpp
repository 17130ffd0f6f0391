#include <cstdio>

#include <gtest/gtest.h>

#include "frames_test_support.h"
#include "hull_modelling/frames/marker_frame.h"
#include "hull_modelling/sim/camera.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling;
using namespace hull_modelling::frames;

namespace {

constexpr double kDeg = M_PI / 180.0;

MarkerFrameConfig referenceOnly(const sim::World& world) {
  MarkerFrameConfig c;
  c.bundle.markers = {
      MarkerSpec{world.marker.family, world.marker.id, world.marker.size, referenceTagPose()}};
  return c;
}

struct ViewResult {
  BundlePose pose;
  Eigen::Isometry3d truth;  // camera_T_hull
};

// The simulator's view of the marker from `distance` m, turned by `angle` about
// the marker's vertical axis, with image noise `seed`.
ViewResult simulatedView(const sim::World& world, const sim::RayCaster& caster,
                         const sim::CameraConfig& config, double distance, double angle,
                         uint32_t seed) {
  const sim::CameraRenderer renderer(caster, config);
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  const Eigen::Vector3d centre = earth_T_tag.translation();
  const Eigen::Vector3d out = -earth_T_tag.linear().col(2);
  const Eigen::Vector3d eye =
      centre + distance * (Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) * out);
  // Aim a little beside the marker, so that it is not at the image centre.
  const Eigen::Isometry3d earth_T_camera =
      test::lookAt(eye, centre + 0.1 * distance * Eigen::Vector3d(0.3, 0.0, 0.2));
  const sim::CameraImage image = renderer.render(earth_T_camera, seed);
  MarkerFramePipeline pipeline(referenceOnly(world));
  GrayImage gray;
  gray.width = image.width;
  gray.height = image.height;
  gray.data = image.data;
  ViewResult r;
  r.pose = pipeline.processImage(0.0, gray, config.model(), nullptr).pose;
  r.truth = earth_T_camera.inverse() * world.earth_T_hull;
  return r;
}

}  // namespace

// `hull` is the reference marker's frame as documented: origin at its centre,
// x along its rows, y into the surface, z up; the simulator's ship and tank agree.
TEST(MarkerPose, ReferenceConventionMatchesTheSimulatedStructures) {
  const Eigen::Isometry3d ref = referenceTagPose();
  EXPECT_TRUE(ref.linear().col(0).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(ref.linear().col(1).isApprox(-Eigen::Vector3d::UnitZ()));  // tag y is down
  EXPECT_TRUE(ref.linear().col(2).isApprox(Eigen::Vector3d::UnitY()));   // into the surface
  EXPECT_TRUE(ref.translation().isZero());
  for (const sim::World& world : {sim::makeHullWorld(), sim::makeTankWorld()}) {
    EXPECT_LT((world.marker.hull_T_tag.matrix() - ref.matrix()).norm(), 1e-9) << world.name;
  }
  EXPECT_TRUE(tagPoseFromXyzRpy(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).isApprox(ref));
  // A marker 1.5 m below, turned 90 deg about z: its rows run along -y... of hull.
  const Eigen::Isometry3d below =
      tagPoseFromXyzRpy(Eigen::Vector3d(0, 0, -1.5), Eigen::Vector3d(0, 0, M_PI / 2));
  EXPECT_TRUE(below.linear().col(0).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(below.linear().col(1).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(below.translation().z(), -1.5, 1e-12);
}

// Views rendered by the simulator from 1 to 6 m, frontal to 60 degrees: every
// view accepted is within three reported standard deviations of the truth and
// 1 degree (none is flipped); at 3 m within 2 cm and 0.5 degrees, and up to 3 m
// every view at 20 degrees or more is accepted. The others are rejected as
// ambiguous or ill-conditioned (frontal views from 3 m on: a tag of 0.4 m seen
// square on fixes its tilt poorly).
TEST(MarkerPose, SimulatedViewsFromOneToSixMetres) {
  sim::HullWorldConfig hull;
  hull.marker_size = 0.4;
  const sim::World world = sim::makeHullWorld(hull);
  sim::RayCaster caster(world);
  caster.setState(world.earth_T_hull, world.water_level);
  sim::CameraConfig config;
  config.threads = 2;
  int valid = 0;
  for (double distance : {1.0, 2.0, 3.0, 4.5, 6.0}) {
    for (double angle : {0.0, 20.0, 40.0, 60.0}) {
      for (uint32_t seed : {1u, 2u}) {
        const ViewResult v = simulatedView(world, caster, config, distance, angle * kDeg, seed);
        const double dt =
            (v.pose.camera_T_hull.inverse().translation() - v.truth.inverse().translation()).norm();
        const double da = test::angleBetween(v.pose.camera_T_hull, v.truth);
        std::printf(
            "%.1f m %2.0f deg seed %u: %s, error %.4f m %.3f deg, %.3f px, ambiguity %.2f, "
            "sigma %.3f m %s\n",
            distance, angle, seed, v.pose.valid ? "valid" : "rejected", dt, da / kDeg,
            v.pose.reprojection_error, v.pose.ambiguity, v.pose.position_sigma,
            v.pose.reason.c_str());
        if (v.pose.markers == 0) {
          // 16 px across at 6 m and 60 deg: lost at the default decimation.
          EXPECT_TRUE(distance >= 6.0 && angle >= 60.0) << distance << " m " << angle << " deg";
          continue;
        }
        if (distance <= 3.0 && angle >= 20.0) {
          EXPECT_TRUE(v.pose.valid) << distance << " m " << angle << " deg: " << v.pose.reason;
        }
        if (!v.pose.valid) {
          EXPECT_TRUE(v.pose.reason.find("ambiguous") != std::string::npos ||
                      v.pose.reason.find("ill-conditioned") != std::string::npos)
              << v.pose.reason;
          continue;
        }
        ++valid;
        // Within three of the reported standard deviations, and never flipped.
        EXPECT_LT(dt, 3.0 * v.pose.position_sigma + 0.002) << distance << " m " << angle << " deg";
        EXPECT_LT(da, 1.0 * kDeg) << distance << " m " << angle << " deg";
        if (distance == 3.0) {
          EXPECT_LT(dt, 0.02) << angle << " deg";
          EXPECT_LT(da, 0.5 * kDeg) << angle << " deg";
        }
        EXPECT_NEAR(v.pose.distance, distance, 0.05 * distance);
        EXPECT_NEAR(v.pose.incidence, angle * kDeg, 3.0 * kDeg);
      }
    }
  }
  EXPECT_GE(valid, 16);
}

// Far and near frontal: the two solutions of the planar ambiguity fit alike,
// and the sighting is rejected rather than taken with a flipped tilt.
TEST(MarkerPose, AmbiguousViewsAreRejectedNotFlipped) {
  const CameraModel camera = test::pinhole(640, 480, 500.0);
  MarkerSpec m;
  m.size = 0.4;
  m.hull_T_tag = referenceTagPose();
  MarkerBundle bundle{{m}};
  int rejected = 0, flipped = 0;
  for (uint32_t seed = 1; seed <= 12; ++seed) {
    const double angle = (seed % 4) * 5.0 * kDeg;
    const Eigen::Vector3d eye =
        Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(0, -7.0, 0);
    const Eigen::Isometry3d hull_T_camera = test::lookAt(eye, Eigen::Vector3d::Zero());
    const GrayImage image = test::renderMarkers({m}, camera, hull_T_camera, 3.0, 3, seed);
    MarkerDetector detector{DetectorConfig()};
    const BundlePose p = estimateBundlePose(detector.detect(image), camera, bundle, PoseConfig());
    if (p.markers == 0) continue;
    if (!p.valid) {
      ++rejected;
      continue;
    }
    if (test::angleBetween(p.camera_T_hull, hull_T_camera.inverse()) > 2.0 * kDeg) ++flipped;
  }
  EXPECT_EQ(flipped, 0);
  EXPECT_GE(rejected, 10);
}

// Two markers as one rigid bundle: the view of only the second gives `hull`
// within 1 cm; both in view are used together.
TEST(MarkerPose, BundleOfTwoMarkers) {
  const CameraModel camera = test::pinhole(640, 480, 500.0);
  MarkerSpec reference{"tag36h11", 0, 0.4, referenceTagPose()};
  MarkerSpec below{"tag36h11", 1, 0.3,
                   tagPoseFromXyzRpy(Eigen::Vector3d(0.2, 0.0, -1.5), Eigen::Vector3d::Zero())};
  MarkerBundle bundle{{reference, below}};
  const std::vector<MarkerSpec> both = {reference, below};

  const Eigen::Isometry3d only_second =
      test::lookAt(Eigen::Vector3d(1.2, -1.1, -1.5), Eigen::Vector3d(0.2, 0.0, -1.5));
  MarkerDetector detector{DetectorConfig()};
  const std::vector<MarkerDetection> seen =
      detector.detect(test::renderMarkers(both, camera, only_second, 1.5, 3, 5));
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].id, 1);
  BundlePose p = estimateBundlePose(seen, camera, bundle, PoseConfig());
  ASSERT_TRUE(p.valid) << p.reason;
  EXPECT_EQ(p.markers, 1);
  EXPECT_LT((p.camera_T_hull.inverse().translation() - only_second.translation()).norm(), 0.01);
  EXPECT_LT(test::angleBetween(p.camera_T_hull, only_second.inverse()), 0.5 * kDeg);

  const Eigen::Isometry3d far =
      test::lookAt(Eigen::Vector3d(2.2, -2.6, -0.6), Eigen::Vector3d(0.1, 0.0, -0.75));
  p = estimateBundlePose(detector.detect(test::renderMarkers(both, camera, far, 1.5, 3, 6)), camera,
                         bundle, PoseConfig());
  ASSERT_TRUE(p.valid) << p.reason;
  EXPECT_EQ(p.markers, 2);
  EXPECT_LT((p.camera_T_hull.inverse().translation() - far.translation()).norm(), 0.015);

  // A marker outside the bundle is not used.
  MarkerBundle other{{MarkerSpec{"tag36h11", 5, 0.4, referenceTagPose()}}};
  p = estimateBundlePose(seen, camera, other, PoseConfig());
  EXPECT_FALSE(p.valid);
  EXPECT_EQ(p.markers, 0);
}

// Corners detected in a distorted image are undistorted before the pose:
// plumb_bob and equidistant lenses give the pose as a pinhole would.
TEST(MarkerPose, DistortedLenses) {
  const MarkerSpec m{"tag36h11", 0, 0.4, referenceTagPose()};
  const Eigen::Isometry3d hull_T_camera =
      test::lookAt(Eigen::Vector3d(-0.9, -2.0, 0.4), Eigen::Vector3d(-0.6, 0.0, 0.3));
  for (const std::string model : {"plumb_bob", "equidistant"}) {
    const double k[9] = {420, 0, 319.5, 0, 420, 239.5, 0, 0, 1};
    const std::vector<double> d = model == "plumb_bob"
                                      ? std::vector<double>{-0.3, 0.1, 0.0005, -0.0005, 0.0}
                                      : std::vector<double>{0.08, -0.02, 0.004, -0.001};
    const CameraModel camera = CameraModel::fromCameraInfo(640, 480, model, d, k);
    const GrayImage image = test::renderMarkers({m}, camera, hull_T_camera, 1.0, 3, 2);
    MarkerDetector detector{DetectorConfig()};
    const std::vector<MarkerDetection> seen = detector.detect(image);
    ASSERT_EQ(seen.size(), 1u) << model;
    const BundlePose p = estimateBundlePose(seen, camera, MarkerBundle{{m}}, PoseConfig());
    ASSERT_TRUE(p.valid) << model << ": " << p.reason;
    EXPECT_LT((p.camera_T_hull.inverse().translation() - hull_T_camera.translation()).norm(), 0.01)
        << model;
    // Without the distortion the same corners give a worse pose.
    CameraModel ignored = camera;
    ignored.model = DistortionModel::kNone;
    const BundlePose q = estimateBundlePose(seen, ignored, MarkerBundle{{m}}, PoseConfig());
    EXPECT_GT(q.reprojection_error, 2.0 * p.reprojection_error) << model;
  }
}
