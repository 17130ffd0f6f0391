#include <apriltag/apriltag.h>
#include <apriltag/apriltag_pose.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/sim/camera.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling::sim;

namespace {

struct Detection {
  int id = -1;
  int hamming = 0;
  Eigen::Vector2d corners[4];
  Eigen::Matrix3d rotation;  // camera_T_tag as estimated by libapriltag
  Eigen::Vector3d translation;
};

// All tag36h11 detections of a mono8 image, full resolution.
std::vector<Detection> detectTags(const CameraImage& image, const CameraConfig& config,
                                  double tag_size) {
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1.0f;
  detector->nthreads = 1;
  std::vector<uint8_t> buffer = image.data;
  image_u8_t im{static_cast<int32_t>(image.width), static_cast<int32_t>(image.height),
                static_cast<int32_t>(image.step), buffer.data()};
  zarray_t* detections = apriltag_detector_detect(detector, &im);
  std::vector<Detection> out;
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det;
    zarray_get(detections, i, &det);
    Detection d;
    d.id = det->id;
    d.hamming = det->hamming;
    // libapriltag puts pixel centres at +0.5; the camera model at integers.
    for (int k = 0; k < 4; ++k)
      d.corners[k] = Eigen::Vector2d(det->p[k][0], det->p[k][1]).array() - 0.5;
    apriltag_detection_info_t info{det,       tag_size,        config.fx,
                                   config.fy, config.cx + 0.5, config.cy + 0.5};
    apriltag_pose_t pose;
    estimate_tag_pose(&info, &pose);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) d.rotation(r, c) = MATD_EL(pose.R, r, c);
      d.translation[r] = MATD_EL(pose.t, r, 0);
    }
    // matd_destroy is not exported by Debian's libapriltag; a matd_t is one calloc block.
    free(pose.R);
    free(pose.t);
    out.push_back(d);
  }
  apriltag_detections_destroy(detections);
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  return out;
}

// Where libapriltag reports p[0..3], in the tag frame (x right, y down).
Eigen::Vector3d tagCorner(int k, double size) {
  const double h = 0.5 * size;
  static const double kX[4] = {-1, 1, 1, -1};
  static const double kY[4] = {1, 1, -1, -1};
  return Eigen::Vector3d(kX[k] * h, kY[k] * h, 0.0);
}

// Corner-like points: local maxima of the Shi-Tomasi response (smaller eigenvalue of
// the 5x5 structure tensor of central differences) above `threshold` grey^2.
std::vector<Eigen::Vector2i> findCorners(const CameraImage& image, double threshold) {
  const int w = image.width, h = image.height;
  std::vector<double> gxx(w * h, 0.0), gyy(w * h, 0.0), gxy(w * h, 0.0), response(w * h, 0.0);
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      const double gx = 0.5 * (image.at(u + 1, v) - image.at(u - 1, v));
      const double gy = 0.5 * (image.at(u, v + 1) - image.at(u, v - 1));
      gxx[v * w + u] = gx * gx;
      gyy[v * w + u] = gy * gy;
      gxy[v * w + u] = gx * gy;
    }
  }
  for (int v = 3; v + 3 < h; ++v) {
    for (int u = 3; u + 3 < w; ++u) {
      double a = 0, b = 0, c = 0;
      for (int dv = -2; dv <= 2; ++dv) {
        for (int du = -2; du <= 2; ++du) {
          const int i = (v + dv) * w + u + du;
          a += gxx[i];
          b += gxy[i];
          c += gyy[i];
        }
      }
      a /= 25, b /= 25, c /= 25;
      response[v * w + u] = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    }
  }
  std::vector<Eigen::Vector2i> corners;
  for (int v = 6; v + 6 < h; ++v) {
    for (int u = 6; u + 6 < w; ++u) {
      const double r = response[v * w + u];
      if (r < threshold) continue;
      bool peak = true;
      for (int dv = -3; dv <= 3 && peak; ++dv) {
        for (int du = -3; du <= 3; ++du) {
          if ((du || dv) && response[(v + dv) * w + u + du] >= r) {
            peak = false;
            break;
          }
        }
      }
      if (peak) corners.emplace_back(u, v);
    }
  }
  return corners;
}

// The ship's starboard shell at x from midships and z above the still water, in
// `earth` (the ship's axes at rest).
Eigen::Vector3d shellPoint(double x, double z) {
  return Eigen::Vector3d(x, -hullHalfBreadth(HullWorldConfig(), x, z), z);
}

// Checks that the marker of `world` is detected in a view from the eye at
// `eye_offset` (in `hull`: x along the tag's rows, -y out of the surface, z up)
// with the right id, its corners within `tolerance` px of the projected true
// corners, and its pose.
void expectMarkerDetected(const World& world, const Eigen::Vector3d& eye_offset, double tolerance) {
  RayCaster caster(world);
  CameraConfig config;
  const CameraRenderer camera(caster, config);
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  const Eigen::Vector3d centre = earth_T_tag.translation();
  const Eigen::Isometry3d earth_T_camera =
      opticalLookAt(centre + world.earth_T_hull.linear() * eye_offset, centre);
  const CameraImage image = camera.render(earth_T_camera, 3);
  const std::vector<Detection> found = detectTags(image, config, world.marker.size);
  ASSERT_EQ(found.size(), 1u);
  const Detection& d = found.front();
  EXPECT_EQ(d.id, world.marker.id);
  EXPECT_EQ(d.hamming, 0);
  const Eigen::Isometry3d camera_T_tag = earth_T_camera.inverse() * earth_T_tag;
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector2d expected;
    ASSERT_TRUE(camera.project(camera_T_tag * tagCorner(k, world.marker.size), &expected));
    EXPECT_LT((d.corners[k] - expected).norm(), tolerance)
        << "corner " << k << " at " << d.corners[k].transpose() << ", expected "
        << expected.transpose();
  }
  // libapriltag's pose of the tag agrees with the true one.
  EXPECT_LT((d.translation - camera_T_tag.translation()).norm(),
            0.01 * camera_T_tag.translation().norm());
  const double angle = Eigen::AngleAxisd(d.rotation.transpose() * camera_T_tag.linear()).angle();
  EXPECT_LT(angle, 2.0 * M_PI / 180.0);
}

}  // namespace

TEST(CameraConfig, IntrinsicsForCameraInfo) {
  CameraConfig config;
  const CameraIntrinsics in = config.intrinsics();
  EXPECT_EQ(in.width, 640u);
  EXPECT_EQ(in.height, 480u);
  EXPECT_EQ(in.distortion_model, "plumb_bob");
  ASSERT_EQ(in.d.size(), 5u);
  for (double d : in.d) EXPECT_EQ(d, 0.0);
  EXPECT_EQ(in.k[0], config.fx);
  EXPECT_EQ(in.k[2], config.cx);
  EXPECT_EQ(in.k[4], config.fy);
  EXPECT_EQ(in.k[5], config.cy);
  EXPECT_EQ(in.k[8], 1.0);
  EXPECT_EQ(in.p[0], config.fx);
  EXPECT_EQ(in.p[2], config.cx);
  EXPECT_EQ(in.p[3], 0.0);
  EXPECT_EQ(in.p[6], config.cy);
  EXPECT_EQ(in.p[10], 1.0);
  EXPECT_EQ(in.r[0] + in.r[4] + in.r[8], 3.0);
  const double fov = config.horizontalFov() * 180.0 / M_PI;
  EXPECT_GT(fov, 60.0);
  EXPECT_LT(fov, 70.0);
}

TEST(CameraRenderer, ProjectionInvertsThePixelRay) {
  const World world = makeTankWorld();
  RayCaster caster(world);
  const CameraRenderer camera(caster, CameraConfig());
  Eigen::Vector2d uv;
  ASSERT_TRUE(camera.project(3.0 * camera.pixelRay(12.25, 401.5), &uv));
  EXPECT_NEAR(uv.x(), 12.25, 1e-9);
  EXPECT_NEAR(uv.y(), 401.5, 1e-9);
  EXPECT_FALSE(camera.project(Eigen::Vector3d(0, 0, -1), &uv));
  const Eigen::Vector3d centre = camera.pixelRay(319.5, 239.5);
  EXPECT_NEAR(centre.z(), 1.0, 1e-12);
}

TEST(CameraMarker, DetectedFromTheFrontWithTrueCorners) {
  // 3 m in front of the marker on the starboard side (outward is -y).
  expectMarkerDetected(makeHullWorld(), Eigen::Vector3d(0.0, -3.0, 0.0), 0.6);
}

TEST(CameraMarker, DetectedFromAnObliqueViewWithTrueCorners) {
  // 45 deg from the side and 20 deg from above, 4 m away.
  expectMarkerDetected(makeHullWorld(), Eigen::Vector3d(2.66, -2.66, 1.37), 0.6);
}

TEST(CameraMarker, OtherIdAndSizeOnTheHullAndTheTank) {
  HullWorldConfig hull;
  hull.marker_id = 17;
  hull.marker_size = 0.3;
  expectMarkerDetected(makeHullWorld(hull), Eigen::Vector3d(-1.0, -2.5, -0.5), 0.6);
  TankWorldConfig tank;
  tank.marker_id = 311;
  expectMarkerDetected(makeTankWorld(tank), Eigen::Vector3d(0.8, -3.5, 0.3), 0.6);
}

TEST(CameraMarker, RejectsAnUnknownFamilyOrId) {
  World world = makeHullWorld();
  RayCaster caster(world);
  world.marker.id = 587;  // tag36h11 has 587 codes
  EXPECT_THROW(CameraRenderer(caster, CameraConfig()), std::invalid_argument);
  world.marker.id = 0;
  world.marker.family = "tag25h9";
  EXPECT_THROW(CameraRenderer(caster, CameraConfig()), std::invalid_argument);
}

TEST(CameraMarker, PixelShowsTheCellOfTheBitPattern) {
  // Aim at the middle of each cell of the tag in turn: the centre pixel is black
  // or white as libapriltag's own rendering of the tag says.
  const World world = makeHullWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.noise_sigma = 0.0;
  config.width = 33;
  config.height = 33;
  config.cx = 16;
  config.cy = 16;
  const CameraRenderer camera(caster, config);
  apriltag_family_t* family = tag36h11_create();
  image_u8_t* truth = apriltag_to_image(family, world.marker.id);
  const double cell = world.marker.size / 8.0;
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  int black = 0, white = 0;
  for (int row = 0; row < 10; ++row) {
    for (int col = 0; col < 10; ++col) {
      const Eigen::Vector3d p =
          earth_T_tag * Eigen::Vector3d((col - 4.5) * cell, (row - 4.5) * cell, 0);
      // From 2 m in front (along -z of the tag), slightly above.
      const Eigen::Vector3d eye = p + earth_T_tag.linear() * Eigen::Vector3d(0, -0.3, -2.0);
      const CameraImage image = camera.render(opticalLookAt(eye, p), 1);
      const uint8_t value = image.at(16, 16);
      if (truth->buf[row * truth->stride + col] < 128) {
        EXPECT_LT(value, 60) << "cell " << row << "," << col;
        ++black;
      } else {
        EXPECT_GT(value, 180) << "cell " << row << "," << col;
        ++white;
      }
    }
  }
  EXPECT_GT(black, 30);
  EXPECT_GT(white, 36);  // the 36 border cells and some bits
  image_u8_destroy(truth);
  tag36h11_destroy(family);
}

TEST(CameraRenderer, OpenSkyAndWaterHaveTheirColours) {
  const World world = makeHullWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.noise_sigma = 0.0;
  config.encoding = "rgb8";
  const CameraRenderer camera(caster, config);
  // Straight up from 30 m off starboard: the zenith colour of the sky.
  const Eigen::Vector3d eye(0.0, -30.0, 5.0);
  const CameraImage up = camera.render(
      opticalLookAt(eye, eye + Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX()), 1);
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(up.at(320, 240, k), camera.toneMap(config.sky_zenith[k])) << "channel " << k;
  // Looking out to sea past the end of the basin, 11 deg up: the top row is sky
  // of the analytic gradient (horizon colour blended towards the zenith with the
  // root of the ray's height), whiter nearer the horizon (row 339.5).
  const Eigen::Vector3d sea_eye(140.0, -30.0, 5.0);
  const Eigen::Isometry3d outwards = opticalLookAt(sea_eye, sea_eye + Eigen::Vector3d(1, 0, 0.2));
  const CameraImage out = camera.render(outwards, 1);
  for (int u : {0, 320, 639}) {
    const Eigen::Vector3d ray = outwards.linear() * camera.pixelRay(u, 0);
    const Eigen::Vector3d sky =
        config.sky_horizon + std::sqrt(ray.z()) * (config.sky_zenith - config.sky_horizon);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(out.at(u, 0, k), camera.toneMap(sky[k]), 1);
  }
  EXPECT_GT(out.at(320, 330, 0), out.at(320, 0, 0) + 20);
  // Straight down: the water, dark and blue-green.
  const CameraImage down = camera.render(
      opticalLookAt(eye, eye - Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX()), 1);
  const uint8_t r = down.at(320, 240, 0), g = down.at(320, 240, 1), b = down.at(320, 240, 2);
  EXPECT_LT(r, g);
  EXPECT_LT(g, b + 30);
  EXPECT_LT(r, 80);
  const Eigen::Vector3d water = 0.98 * config.water_body + 0.02 * config.sky_zenith;
  EXPECT_NEAR(r, camera.toneMap(water[0]), 1);
  EXPECT_NEAR(b, camera.toneMap(water[2]), 1);
}

TEST(CameraRenderer, CentrePixelShowsTheSurfaceItsRayHits) {
  // Looking at the hull side 3 m forward of the marker: the centre pixel is the
  // hull's albedo at the hit point, lit by the sun.
  const World world = makeHullWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.noise_sigma = 0.0;
  config.encoding = "rgb8";
  const CameraRenderer camera(caster, config);
  const Eigen::Vector3d target = shellPoint(3.0, 1.8);
  const Eigen::Vector3d eye = target + Eigen::Vector3d(0, -6, 0);
  const Eigen::Isometry3d pose = opticalLookAt(eye, target);
  const CameraImage image = camera.render(pose, 1);
  const Eigen::Vector3d ray = pose.linear() * camera.pixelRay(320, 240);
  const RayHit hit = caster.cast(eye, ray, 0.05, 200.0, WaterMode::kStop);
  ASSERT_TRUE(hit.hit);
  ASSERT_EQ(hit.material, Material::kHull);
  const Eigen::Vector3f albedo =
      surfaceAlbedo(Material::kHull, hit.local_point, Eigen::Vector3d::UnitY(), 6.0 / 500.0);
  const double light =
      config.ambient +
      (1 - config.ambient) * std::max(0.0, hit.normal.dot(config.sun_direction.normalized()));
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(image.at(320, 240, k), camera.toneMap(albedo[k] * light), 2) << "channel " << k;
}

TEST(CameraTexture, HullViewIsRichInCorners) {
  const World world = makeHullWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.noise_sigma = 0.0;
  const CameraRenderer camera(caster, config);
  // 4 m off the starboard side, 15 m forward of midships: the hull fills the view.
  const Eigen::Vector3d target = shellPoint(15.0, 2.0);
  const CameraImage hull =
      camera.render(opticalLookAt(target + Eigen::Vector3d(0, -4, 0), target), 1);
  // Corners with gradients of 5 grey levels per pixel or more across two directions
  // abound, and cover the whole image: most cells of an 8 x 6 grid hold some.
  const std::vector<Eigen::Vector2i> corners = findCorners(hull, 25.0);
  EXPECT_GT(corners.size(), 300u);
  std::vector<int> cells(48, 0);
  for (const Eigen::Vector2i& c : corners) ++cells[(c.y() / 80) * 8 + c.x() / 80];
  EXPECT_GE(std::count_if(cells.begin(), cells.end(), [](int n) { return n >= 3; }), 40);
  // The open sky has none.
  const Eigen::Vector3d eye(0.0, -30.0, 5.0);
  const CameraImage sky = camera.render(opticalLookAt(eye, eye + Eigen::Vector3d(0, -1, 0.8)), 1);
  EXPECT_TRUE(findCorners(sky, 25.0).empty());
}

// Below the waterline the shell is fouled: its surface holds far more fine
// detail (barnacles 3 to 9 mm across, slime edges) than the painted shell above
// the water: the mean step of the albedo between samples 1 mm apart, over a
// 2 x 0.5 m stretch of each, seen from 0.6 m (1 mm pixels).
TEST(CameraTexture, TheFouledShellBelowTheWaterHoldsFineDetail) {
  const World world = makeHullWorld();
  RayCaster caster(world);
  auto detail = [&](double z) {
    const RayHit h = caster.cast(Eigen::Vector3d(6, -30, z), Eigen::Vector3d::UnitY(), 0, 100);
    EXPECT_TRUE(h.hit);
    double sum = 0.0;
    int n = 0;
    for (double t = 0.0; t < 0.5; t += 0.01) {
      float last = -1.0f;
      for (double x = 0.0; x < 2.0; x += 0.001) {
        const Eigen::Vector3d p = h.local_point + Eigen::Vector3d(x, 0.0, t);
        const float v = surfaceAlbedo(h.material, p, -Eigen::Vector3d::UnitY(), 0.001).mean();
        if (last >= 0.0f) sum += std::abs(v - last), ++n;
        last = v;
      }
    }
    return std::make_pair(h.material, sum / n);
  };
  const auto [below, fouled] = detail(-2.5);
  const auto [above, painted] = detail(2.0);
  EXPECT_EQ(below, Material::kUnderwaterHull);
  EXPECT_EQ(above, Material::kHull);
  EXPECT_GT(fouled, 1.6 * painted);  // 2.0 here
}

TEST(CameraTexture, PatternIsFixedToTheSurface) {
  // Two views of the hull side from 0.5 m apart along the ship, both facing it
  // squarely: a patch around the same surface point looks the same in both.
  const World world = makeHullWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.noise_sigma = 0.0;
  const CameraRenderer camera(caster, config);
  const Eigen::Vector3d target = shellPoint(5.0, 2.0);
  const Eigen::Isometry3d a = opticalLookAt(target + Eigen::Vector3d(0, -5, 0), target);
  const Eigen::Isometry3d b =
      opticalLookAt(target + Eigen::Vector3d(0.5, -5, 0), target + Eigen::Vector3d(0.5, 0, 0));
  const CameraImage ia = camera.render(a, 1), ib = camera.render(b, 1);
  const RayHit hit =
      caster.cast(a.translation(), a.linear() * camera.pixelRay(320, 240), 0.05, 200.0);
  ASSERT_TRUE(hit.hit);
  Eigen::Vector2d pa, pb;
  ASSERT_TRUE(camera.project(a.inverse() * hit.point, &pa));
  ASSERT_TRUE(camera.project(b.inverse() * hit.point, &pb));
  EXPECT_NEAR(pb.x(), 270.0, 2.0);  // moved 0.5 m at 5 m: 50 px
  const int ua = std::lround(pa.x()), va = std::lround(pa.y());
  const int ub = std::lround(pb.x()), vb = std::lround(pb.y());
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int n = 0;
  for (int dv = -20; dv <= 20; ++dv) {
    for (int du = -20; du <= 20; ++du, ++n) {
      const double x = ia.at(ua + du, va + dv), y = ib.at(ub + du, vb + dv);
      sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y;
    }
  }
  const double cov = sab / n - sa * sb / (n * double(n));
  const double var_a = saa / n - sa * sa / (n * double(n));
  const double var_b = sbb / n - sb * sb / (n * double(n));
  ASSERT_GT(var_a, 25.0);  // the patch is textured
  EXPECT_GT(cov / std::sqrt(var_a * var_b), 0.9);
}

TEST(CameraNoise, SameSeedSameImageOtherSeedOtherNoise) {
  const World world = makeHullWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.width = 160;
  config.height = 120;
  config.fx = config.fy = 125;
  config.cx = 79.5;
  config.cy = 59.5;
  config.noise_sigma = 3.0;
  const CameraRenderer camera(caster, config);
  const Eigen::Vector3d target = world.earth_T_hull * Eigen::Vector3d(0.0, 0.0, 0.0);
  const Eigen::Isometry3d pose = opticalLookAt(target + Eigen::Vector3d(2, -8, 1), target);
  const CameraImage a = camera.render(pose, 5), b = camera.render(pose, 5),
                    c = camera.render(pose, 6);
  EXPECT_EQ(a.data, b.data);
  ASSERT_EQ(a.data.size(), c.data.size());
  double diff = 0.0, sum = 0.0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    diff += std::abs(int(a.data[i]) - int(c.data[i]));
    sum += int(a.data[i]) - int(c.data[i]);
  }
  diff /= a.data.size();
  // |X - Y| of two N(0, 3^2) draws averages 2 * 3 / sqrt(pi) = 3.4.
  EXPECT_GT(diff, 2.5);
  EXPECT_LT(diff, 4.2);
  EXPECT_LT(std::abs(sum / a.data.size()), 0.3);
  // Two threads give the same image as one.
  config.threads = 2;
  const CameraRenderer two(caster, config);
  EXPECT_EQ(two.render(pose, 5).data, a.data);
  // Without noise the seed does not matter.
  config.noise_sigma = 0.0;
  const CameraRenderer clean(caster, config);
  EXPECT_EQ(clean.render(pose, 1).data, clean.render(pose, 2).data);
}

TEST(CameraImageLayout, Mono8AndRgb8) {
  const World world = makeTankWorld();
  RayCaster caster(world);
  CameraConfig config;
  config.width = 64;
  config.height = 48;
  config.fx = config.fy = 50;
  config.cx = 31.5;
  config.cy = 23.5;
  const Eigen::Isometry3d pose =
      opticalLookAt(Eigen::Vector3d(0, -25, 2), Eigen::Vector3d(0, 0, 2));
  const CameraImage mono = CameraRenderer(caster, config).render(pose, 1);
  EXPECT_EQ(mono.encoding, "mono8");
  EXPECT_EQ(mono.width, 64u);
  EXPECT_EQ(mono.height, 48u);
  EXPECT_EQ(mono.step, 64u);
  EXPECT_EQ(mono.data.size(), 64u * 48u);
  config.encoding = "rgb8";
  const CameraImage rgb = CameraRenderer(caster, config).render(pose, 1);
  EXPECT_EQ(rgb.encoding, "rgb8");
  EXPECT_EQ(rgb.step, 3u * 64u);
  EXPECT_EQ(rgb.data.size(), 3u * 64u * 48u);
  // The grey image is the luminance of the colour one (up to noise and rounding).
  double diff = 0.0;
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) {
      const double grey =
          0.299 * rgb.at(u, v, 0) + 0.587 * rgb.at(u, v, 1) + 0.114 * rgb.at(u, v, 2);
      diff += std::abs(grey - mono.at(u, v));
    }
  }
  EXPECT_LT(diff / (64 * 48), 8.0);
  config.encoding = "bgr8";
  EXPECT_THROW(CameraRenderer(caster, config), std::invalid_argument);
}

TEST(CameraUnderwater, DarkerAndBluerWithDistanceThanInAir) {
  const World world = makeHullWorld();
  RayCaster caster(world);
  // A point on the hull 2 m below the still water, 10 m forward of midships.
  const RayHit side = caster.cast(Eigen::Vector3d(10, -30, -2), Eigen::Vector3d::UnitY(), 0, 100);
  ASSERT_TRUE(side.hit);
  ASSERT_EQ(side.material, Material::kUnderwaterHull);
  CameraConfig air;
  air.encoding = "rgb8";
  air.noise_sigma = 0.0;
  air.width = 160;
  air.height = 120;
  air.fx = air.fy = 125;
  air.cx = 79.5;
  air.cy = 59.5;
  CameraConfig water = air;
  water.underwater = true;
  const CameraRenderer in_air(caster, air), in_water(caster, water);
  // Mean of each channel over the central 40 x 40 pixels, which see the hull.
  auto centreMean = [](const CameraImage& image, int channel) -> double {
    double sum = 0.0;
    for (int v = 40; v < 80; ++v) {
      for (int u = 60; u < 100; ++u) sum += image.at(u, v, channel);
    }
    return sum / 1600.0;
  };
  double air_r[2], air_g[2], air_b[2], sea_r[2], sea_g[2], sea_b[2];
  const double distances[2] = {1.5, 6.0};
  for (int i = 0; i < 2; ++i) {
    const Eigen::Isometry3d pose =
        opticalLookAt(side.point - distances[i] * Eigen::Vector3d::UnitY(), side.point);
    const CameraImage a = in_air.render(pose, 1), w = in_water.render(pose, 1);
    air_r[i] = centreMean(a, 0), air_g[i] = centreMean(a, 1), air_b[i] = centreMean(a, 2);
    sea_r[i] = centreMean(w, 0), sea_g[i] = centreMean(w, 1), sea_b[i] = centreMean(w, 2);
  }
  // In air the hull looks about the same from both distances (the patch seen
  // from 6 m holds other texture too).
  EXPECT_NEAR(air_g[0], air_g[1], 0.25 * air_g[0]);
  // Under water it fades with distance, red first.
  EXPECT_LT(sea_r[1], 0.6 * sea_r[0]);
  EXPECT_LT(sea_g[1], sea_g[0]);
  EXPECT_LT(sea_r[1], 0.6 * air_r[1]);
  EXPECT_LT(sea_g[1], air_g[1]);
  // Bluer than in air, and more so with distance.
  EXPECT_GT(sea_b[1] - sea_r[1], air_b[1] - air_r[1] + 10.0);
  EXPECT_GT(sea_b[1] / sea_r[1], sea_b[0] / sea_r[0]);
}
