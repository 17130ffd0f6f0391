#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/sim/lidar.h"
#include "hull_modelling/sim/ray_caster.h"

using namespace hull_modelling::sim;

namespace {

// A world whose structure is one large vertical wall at x = 10 in `hull` = `earth`.
World wallWorld() {
  World w;
  w.name = "wall";
  auto& v = w.structure.mesh.vertices;
  v.push_back({10, -100, -100});
  v.push_back({10, 100, -100});
  v.push_back({10, 100, 100});
  v.push_back({10, -100, 100});
  w.structure.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  w.structure.materials = {Material::kHull, Material::kHull};
  return w;
}

LidarConfig exactConfig() {
  LidarConfig c;
  c.rows = 65;  // row 32 is horizontal
  c.columns = 1024;
  c.range_noise = 0.0;
  c.range_noise_per_m = 0.0;
  c.dropout = 0.0;
  c.min_signal = 0.0;
  c.max_incidence = M_PI / 2;
  return c;
}

}  // namespace

TEST(Lidar, ColumnAndRowGeometryFollowOusterRos) {
  LidarConfig c;
  EXPECT_NEAR(lidarColumnAzimuth(c, 0), M_PI, 1e-12);
  EXPECT_NEAR(lidarColumnAzimuth(c, 512), 0.0, 1e-12);  // faces +x
  EXPECT_NEAR(lidarColumnAzimuth(c, 256), M_PI / 2, 1e-12);
  EXPECT_NEAR(lidarRowElevation(c, 0), 22.5 * M_PI / 180, 1e-6);
  EXPECT_NEAR(lidarRowElevation(c, 63), -22.5 * M_PI / 180, 1e-6);
}

TEST(Lidar, RangesToAPlaneMatchTheAnalyticRanges) {
  const World w = wallWorld();
  RayCaster caster(w);
  const LidarConfig c = exactConfig();
  LidarSimulator lidar(caster, c);
  const auto cloud = lidar.sweep(
      5.0, [](double) { return Eigen::Isometry3d::Identity(); }, 1);
  ASSERT_EQ(cloud.width, 1024u);
  ASSERT_EQ(cloud.height, 65u);
  EXPECT_DOUBLE_EQ(cloud.stamp, 5.0);
  size_t checked = 0;
  for (int r = 0; r < c.rows; ++r) {
    for (int col = 0; col < c.columns; ++col) {
      const size_t i = r * c.columns + col;
      EXPECT_EQ(cloud.ring[i], r);
      EXPECT_NEAR(cloud.time[i], 0.1 * col / 1024.0, 1e-9);
      const double az = lidarColumnAzimuth(c, col), el = lidarRowElevation(c, r);
      const double dx = std::cos(el) * std::cos(az);
      if (dx <= 0.1) {  // looking away from the wall or past 100 m
        EXPECT_FALSE(cloud.isValid(i));
        continue;
      }
      const double expected = 10.0 / dx;
      if (expected > c.range_max) continue;
      ASSERT_TRUE(cloud.isValid(i)) << r << " " << col;
      EXPECT_NEAR(cloud.points[i].norm(), expected, 2e-4 * expected);
      EXPECT_NEAR(cloud.points[i].x(), 10.0, 2e-3);
      EXPECT_NEAR(cloud.range_mm[i], expected * 1000.0, 1.0);
      ++checked;
    }
  }
  EXPECT_GT(checked, 20000u);
  // Straight ahead: exactly 10 m.
  EXPECT_NEAR(cloud.points[32 * 1024 + 512].x(), 10.0, 1e-5);
}

TEST(Lidar, RangesToACylinderMatchTheAnalyticRanges) {
  TankWorldConfig tank;
  tank.segments = 720;  // chord error 15 * (1 - cos(0.25 deg)) = 0.14 mm
  const World w = makeTankWorld(tank);
  RayCaster caster(w);
  const LidarConfig c = exactConfig();
  LidarSimulator lidar(caster, c);
  const Eigen::Vector3d o(30, 2, 10);
  const auto cloud = lidar.sweep(
      0.0, [&](double) { return Eigen::Isometry3d(Eigen::Translation3d(o)); }, 1);
  size_t checked = 0;
  const int r = 32;  // horizontal beam
  for (int col = 0; col < c.columns; ++col) {
    const double az = lidarColumnAzimuth(c, col);
    const Eigen::Vector2d d(std::cos(az), std::sin(az));
    // |o + t d| = R in the horizontal plane.
    const double b = o.head<2>().dot(d);
    const double disc = b * b - (o.head<2>().squaredNorm() - 15.0 * 15.0);
    if (disc < 1.0) continue;  // misses or grazes the wall
    const double t = -b - std::sqrt(disc);
    if (t <= 0) continue;
    const size_t i = r * c.columns + col;
    ASSERT_TRUE(cloud.isValid(i)) << col;
    EXPECT_NEAR(cloud.points[i].norm(), t, 0.005) << col;
    ++checked;
  }
  EXPECT_GT(checked, 50u);
}

// The flooded tank's water is inside the wall: from wherever the MAV flies
// outside (its circles 8 m off the wall, above the roof), every sweep is the
// dry tank's, bit for bit; inside, above the water, the surface swallows the
// beams that reach it. (The sensor stays off the azimuths of the wall's vertex
// columns: a ray aimed exactly along a seam of the mesh can slip through it.)
TEST(Lidar, TheFloodedTankLooksDryFromOutside) {
  TankWorldConfig dry_config, wet_config;
  wet_config.fill_level = 16.0;
  const World dry = makeTankWorld(dry_config), wet = makeTankWorld(wet_config);
  ASSERT_TRUE(wet.has_water);
  RayCaster dry_caster(dry), wet_caster(wet);
  const LidarConfig c;
  LidarSimulator dry_lidar(dry_caster, c), wet_lidar(wet_caster, c);
  auto sweeps = [&](const Eigen::Vector3d& o, double yaw, uint32_t seed) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = o;
    pose.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));  // pitched down
    const auto f = [&](double) { return pose; };
    return std::make_pair(dry_lidar.sweep(0.0, f, seed), wet_lidar.sweep(0.0, f, seed));
  };
  uint32_t seed = 1;
  for (const double z : {2.0, 7.0, 17.0, 24.0}) {
    for (const double phi : {0.1, 2.0, 4.0}) {
      const Eigen::Vector3d o(23.0 * std::cos(phi), 23.0 * std::sin(phi), z);
      const auto [a, b] = sweeps(o, phi + M_PI, seed++);
      size_t valid = 0;
      for (size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a.isValid(i), b.isValid(i)) << z << " " << phi << " " << i;
        if (!a.isValid(i)) continue;
        ASSERT_EQ(a.points[i], b.points[i]);
        ++valid;
      }
      EXPECT_GT(valid, 10000u) << z << " " << phi;
    }
  }
  // Inside, 2 m above the water, pitched down: the dry tank's floor and lower
  // wall are gone, lost at the surface.
  const auto [a, b] = sweeps(Eigen::Vector3d(0.0, 0.0, 18.0), 0.0, 99);
  size_t lost = 0, below = 0, above = 0, kept = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!a.isValid(i)) continue;
    const double z =
        18.0 + (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()) * a.points[i].cast<double>()).z();
    // Beams that end on the wall within a few mm below the surface cross it
    // between the wall's flats and its vertices, where the water disc ends.
    if (z < 15.95) {
      ++below;
      lost += !b.isValid(i);
    } else if (z > 16.05) {
      ++above;
      kept += b.isValid(i) && b.points[i] == a.points[i];
    }
  }
  EXPECT_GT(below, 1000u);
  EXPECT_EQ(lost, below);
  EXPECT_GT(above, 1000u);
  EXPECT_EQ(kept, above);
}

TEST(Lidar, EachColumnIsMeasuredFromThePoseAtItsFiringTime) {
  const World w = wallWorld();
  RayCaster caster(w);
  const LidarConfig c = exactConfig();
  LidarSimulator lidar(caster, c);
  // Moving towards the wall at 1.5 m/s.
  const auto pose = [](double t) {
    return Eigen::Isometry3d(Eigen::Translation3d(1.5 * (t - 2.0), 0, 0));
  };
  const auto cloud = lidar.sweep(2.0, pose, 1);
  // Column 512 (facing the wall) fires 50 ms into the sweep, 7.5 cm closer.
  EXPECT_NEAR(cloud.points[32 * 1024 + 512].x(), 10.0 - 0.075, 1e-4);
  EXPECT_NEAR(cloud.time[32 * 1024 + 512], 0.05, 1e-9);
}

TEST(Lidar, NoiseDropoutsAndSeeds) {
  const World w = wallWorld();
  RayCaster caster(w);
  LidarConfig c = exactConfig();
  c.range_noise = 0.02;
  c.dropout = 0.1;
  LidarSimulator lidar(caster, c);
  const auto identity = [](double) { return Eigen::Isometry3d::Identity(); };
  const auto a = lidar.sweep(0.0, identity, 7);
  const auto b = lidar.sweep(0.0, identity, 7);
  const auto other = lidar.sweep(0.0, identity, 8);
  double sum2 = 0;
  size_t n = 0, lost = 0, candidates = 0, differ = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.range_mm[i], b.range_mm[i]);
    differ += a.range_mm[i] != other.range_mm[i];
    const int row = i / 1024, col = i % 1024;
    const double dx = std::cos(lidarRowElevation(c, row)) * std::cos(lidarColumnAzimuth(c, col));
    if (dx < 0.3) continue;
    ++candidates;
    if (!a.isValid(i)) {
      ++lost;
      continue;
    }
    const double e = a.points[i].norm() - 10.0 / dx;
    sum2 += e * e;
    ++n;
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.02, 0.002);
  EXPECT_NEAR(static_cast<double>(lost) / candidates, 0.1, 0.02);
  EXPECT_GT(differ, 1000u);
}

TEST(Lidar, WaterGivesNoReturn) {
  const World w = makeHullWorld();
  RayCaster caster(w);
  LidarConfig c = exactConfig();
  LidarSimulator lidar(caster, c);
  // 3 m above open water, 22 m from the ship and the far quay: beams 11 deg or
  // more below the horizon reach the water within 15 m and are lost.
  const auto cloud = lidar.sweep(
      0.0, [](double) { return Eigen::Isometry3d(Eigen::Translation3d(0, -30, 3)); }, 1);
  for (int r = 48; r < c.rows; ++r) {
    for (int col = 0; col < 1024; col += 64) EXPECT_FALSE(cloud.isValid(r * 1024 + col));
  }
}
