#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/sim/lidar.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"
#include "hull_modelling/tsdf/icp.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"

using namespace hull_modelling;
using namespace hull_modelling::tsdf;
using Eigen::Isometry3d;
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

constexpr double kDeg = M_PI / 180.0;

Isometry3d pose(const Vector3d& t, double yaw, double pitch = 0.0, double roll = 0.0) {
  Isometry3d p = Isometry3d::Identity();
  p.linear() =
      (Eigen::AngleAxisd(yaw, Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Vector3d::UnitX()))
          .toRotationMatrix();
  p.translation() = t;
  return p;
}

double angleBetween(const Isometry3d& a, const Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

// A room with a pillar and a crate: the inside of box [lo, hi] and two solid boxes.
struct Room {
  Vector3f lo{-5.0f, -4.0f, 0.0f}, hi{6.0f, 4.5f, 3.5f};
  std::vector<std::pair<Vector3f, Vector3f>> solids = {
      {{1.5f, 1.0f, 0.0f}, {2.3f, 1.8f, 3.5f}},      // pillar
      {{-3.0f, -3.0f, 0.0f}, {-1.8f, -2.2f, 1.0f}},  // crate
      {{3.0f, -2.5f, 0.0f}, {3.6f, -1.5f, 1.8f}},    // cabinet
  };

  // Distance along the unit ray to the first surface, or nullopt.
  std::optional<float> hit(const Vector3f& o, const Vector3f& d) const {
    float best = std::numeric_limits<float>::infinity();
    // Inside of the room: the nearest exit.
    for (int k = 0; k < 3; ++k) {
      if (d[k] > 1e-6f) best = std::min(best, (hi[k] - o[k]) / d[k]);
      if (d[k] < -1e-6f) best = std::min(best, (lo[k] - o[k]) / d[k]);
    }
    for (const auto& s : solids) {
      float t_near = -std::numeric_limits<float>::infinity();
      float t_far = std::numeric_limits<float>::infinity();
      bool miss = false;
      for (int k = 0; k < 3; ++k) {
        if (std::abs(d[k]) < 1e-9f) {
          if (o[k] < s.first[k] || o[k] > s.second[k]) miss = true;
          continue;
        }
        const float t1 = (s.first[k] - o[k]) / d[k], t2 = (s.second[k] - o[k]) / d[k];
        t_near = std::max(t_near, std::min(t1, t2));
        t_far = std::min(t_far, std::max(t1, t2));
      }
      if (!miss && t_near <= t_far && t_near > 0.0f) best = std::min(best, t_near);
    }
    if (!std::isfinite(best) || best <= 0.0f) return std::nullopt;
    return best;
  }
};

// A spinning-LiDAR-like scan (rows x columns over +/- 30 deg elevation) of the
// room from world_T_sensor, points in the sensor frame with 1 cm range noise.
std::vector<Vector3f> scanRoom(const Room& room, const Isometry3d& world_T_sensor, uint32_t seed,
                               int rows = 24, int columns = 360) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  const Eigen::Isometry3f t = world_T_sensor.cast<float>();
  std::vector<Vector3f> points;
  for (int r = 0; r < rows; ++r) {
    const float el = static_cast<float>((-30.0 + 60.0 * r / (rows - 1)) * kDeg);
    for (int c = 0; c < columns; ++c) {
      const float az = static_cast<float>(2.0 * M_PI * c / columns);
      const Vector3f d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const std::optional<float> h = room.hit(t.translation(), t.linear() * d);
      if (h) points.push_back(d * (*h + noise(rng)));
    }
  }
  return points;
}

IntegratorConfig roomIntegrator() {
  IntegratorConfig c;
  c.height_threshold = -100.0f;
  c.robot_radius = 0.3f;
  return c;
}

// The room integrated at 0.15 m voxels from a few known poses.
void buildRoom(TsdfLayer* layer, const Room& room) {
  TsdfIntegrator integrator(layer, roomIntegrator());
  uint32_t seed = 1;
  for (const Isometry3d& p :
       {pose({0.0, 0.0, 1.5}, 0.0), pose({1.0, -1.0, 1.2}, 0.7), pose({-1.5, 1.0, 1.8}, -0.4),
        pose({2.5, 2.5, 1.5}, 2.0), pose({-2.0, -1.0, 1.0}, 1.2)}) {
    integrator.integrate(p.cast<float>(), scanRoom(room, p, seed++));
  }
}

}  // namespace

TEST(TsdfIcpSample, TrilinearDistanceAndGradientOfALinearFieldAreExact) {
  // d = n . p - 0.3 in every voxel of two neighbouring blocks: the trilinear
  // interpolation of a linear field is the field itself, also across blocks.
  TsdfLayer layer(0.1f, 8);
  const Vector3f n = Vector3f(0.3f, -0.5f, 0.8f).normalized();
  for (int x = -8; x < 16; ++x) {
    for (int y = 0; y < 8; ++y) {
      for (int z = 0; z < 8; ++z) {
        const Index3 g(x, y, z);
        TsdfVoxel* v = layer.voxel(g, true);
        v->distance = n.dot(layer.voxelCentre(g)) - 0.3f;
        v->weight = 1.0f;
      }
    }
  }
  for (const Vector3f& p : {Vector3f(0.33f, 0.41f, 0.27f), Vector3f(0.79f, 0.2f, 0.6f),
                            Vector3f(-0.02f, 0.35f, 0.5f)}) {
    const std::optional<DistanceSample> s = sampleDistance(layer, p, 0.5f);
    ASSERT_TRUE(s) << p.transpose();
    EXPECT_NEAR(s->distance, n.dot(p) - 0.3f, 1e-5f) << p.transpose();
    EXPECT_NEAR((s->gradient - n).norm(), 0.0f, 1e-4f) << p.transpose();
  }
  // Hand-computed: halfway between two voxel centres along x only.
  TsdfLayer small(1.0f, 4);
  for (int c = 0; c < 8; ++c) {
    TsdfVoxel* v = small.voxel(Index3(c & 1, (c >> 1) & 1, (c >> 2) & 1), true);
    v->distance = (c & 1) ? 2.0f : 1.0f;
    v->weight = 1.0f;
  }
  // Voxel centres at 0.5 and 1.5: p = (0.75, 0.9, 1.2) is a quarter of the way along x.
  const std::optional<DistanceSample> h = sampleDistance(small, Vector3f(0.75f, 0.9f, 1.2f), 0.5f);
  ASSERT_TRUE(h);
  EXPECT_FLOAT_EQ(h->distance, 1.25f);  // 1 + 0.25 * (2 - 1)
  EXPECT_TRUE(h->gradient.isApprox(Vector3f(1.0f, 0.0f, 0.0f)));
  // With up to three corners below the weight the plane through the others
  // gives the same answer on a linear field; with four there is no sample.
  for (int c : {7, 2, 4}) {
    small.voxel(Index3(c & 1, (c >> 1) & 1, (c >> 2) & 1))->weight = 0.1f;
    const std::optional<DistanceSample> p =
        sampleDistance(small, Vector3f(0.75f, 0.9f, 1.2f), 0.5f);
    ASSERT_TRUE(p) << c;
    EXPECT_NEAR(p->distance, 1.25f, 1e-5f) << c;
    EXPECT_TRUE(p->gradient.isApprox(Vector3f(1.0f, 0.0f, 0.0f), 1e-5f)) << c;
  }
  small.voxel(Index3(1, 0, 0))->weight = 0.0f;
  EXPECT_FALSE(sampleDistance(small, Vector3f(0.75f, 0.9f, 1.2f), 0.5f));
  EXPECT_FALSE(sampleDistance(small, Vector3f(5.5f, 0.5f, 0.5f), 0.0f));
  EXPECT_FALSE(sampleDistance(small, Vector3f(NAN, 0.5f, 0.5f), 0.0f));
}

TEST(TsdfIcp, RemovesAnInjectedOffsetOf30CmAnd2Degrees) {
  const Room room;
  TsdfLayer layer(0.15f, 16);
  buildRoom(&layer, room);
  const TsdfIcp icp(layer, TsdfIcpConfig());
  const Isometry3d truth = pose({0.5, 0.5, 1.4}, 0.3);
  const std::vector<Vector3f> scan = scanRoom(room, truth, 99);
  // 0.3 m and 2 degrees, in a direction that touches every axis.
  const Isometry3d offset =
      pose(Vector3d(0.2, -0.17, 0.14).normalized() * 0.3, 1.4 * kDeg, -1.0 * kDeg, 1.0 * kDeg);
  ASSERT_NEAR(offset.translation().norm(), 0.3, 1e-9);
  ASSERT_NEAR(Eigen::AngleAxisd(offset.linear()).angle(), 2.0 * kDeg, 0.05 * kDeg);
  const Isometry3d initial = offset * truth;
  const TsdfIcpResult r = icp.align(scan, initial);
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kAccepted);
  EXPECT_LT((r.pose.translation() - truth.translation()).norm(), 0.02);
  EXPECT_LT(angleBetween(r.pose, truth), 0.1 * kDeg);
  EXPECT_EQ(r.constrained_directions, 6);
  EXPECT_LT(r.residual_after, 0.5 * r.residual_before);
  EXPECT_GT(r.matched, r.matched_before);
  EXPECT_LE(r.points, 2000u);
  EXPECT_GT(r.iterations, 1);
  EXPECT_TRUE(r.solution.isApprox(r.pose));
}

TEST(TsdfIcp, ACorrectPoseIsNotDegraded) {
  const Room room;
  TsdfLayer layer(0.15f, 16);
  buildRoom(&layer, room);
  const TsdfIcp icp1(layer, TsdfIcpConfig());
  TsdfIcpConfig config;
  config.threads = 2;  // the same answer as with one thread (checked below)
  const TsdfIcp icp2(layer, config);
  const Isometry3d truth = pose({-0.5, -0.8, 1.6}, -1.0);
  const std::vector<Vector3f> scan = scanRoom(room, truth, 5);
  const TsdfIcpResult r = icp1.align(scan, truth);
  // Accepted or not, the pose stays where it was (within the TSDF's own error
  // at 0.15 m voxels).
  EXPECT_LT((r.pose.translation() - truth.translation()).norm(), 0.01) << r.reason;
  EXPECT_LT(angleBetween(r.pose, truth), 0.1 * kDeg) << r.reason;
  EXPECT_LE(r.residual_after, r.residual_before + 1e-4);
  const TsdfIcpResult r2 = icp2.align(scan, truth);
  EXPECT_NEAR((r2.solution.matrix() - r.solution.matrix()).norm(), 0.0, 1e-6);
}

TEST(TsdfIcp, ASinglePlaneIsConstrainedWithoutSliding) {
  // A floor seen from above: height, roll and pitch are observed; x, y and yaw not.
  TsdfLayer layer(0.15f, 16);
  TsdfIntegrator integrator(&layer, roomIntegrator());
  auto scanFloor = [](const Isometry3d& world_T_sensor) {
    const Eigen::Isometry3f t = world_T_sensor.cast<float>();
    std::vector<Vector3f> points;
    for (int r = 0; r < 30; ++r) {
      for (int c = 0; c < 90; ++c) {
        const float el = static_cast<float>((-80.0 + 50.0 * r / 29.0) * kDeg);
        const float az = static_cast<float>(4.0 * c * kDeg);
        const Vector3f d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        const Vector3f dw = t.linear() * d;
        if (dw.z() > -0.05f) continue;
        points.push_back(d * (-t.translation().z() / dw.z()));
      }
    }
    return points;
  };
  for (const Isometry3d& p : {pose({0, 0, 2.0}, 0.0), pose({1, 1, 2.2}, 0.5)}) {
    integrator.integrate(p.cast<float>(), scanFloor(p));
  }
  const Isometry3d truth = pose({0.4, 0.3, 2.1}, 0.2);
  const std::vector<Vector3f> scan = scanFloor(truth);
  // Off by 0.1 m along the floor, 0.1 m up, 2 degrees of yaw and 1 of roll.
  const Isometry3d offset = pose({0.08, -0.06, 0.1}, 2.0 * kDeg, 0.0, 1.0 * kDeg);
  const Isometry3d initial = offset * truth;
  const TsdfIcp icp(layer, TsdfIcpConfig());
  const TsdfIcpResult r = icp.align(scan, initial);
  ASSERT_TRUE(r.accepted) << r.reason;
  EXPECT_EQ(r.constrained_directions, 3);
  // Height and tilt are right again...
  EXPECT_NEAR(r.pose.translation().z(), truth.translation().z(), 0.01);
  const Vector3d up = r.pose.linear().col(2), true_up = truth.linear().col(2);
  EXPECT_LT(std::acos(std::min(1.0, up.dot(true_up))), 0.1 * kDeg);
  // ...and nothing slid along the floor or turned about its normal.
  const Isometry3d delta = r.pose * initial.inverse();
  Vector3d centre = Vector3d::Zero();
  for (const Vector3f& p : scan) centre += initial * p.cast<double>();
  centre /= scan.size();
  EXPECT_LT((delta * centre - centre).head<2>().norm(), 0.005);
  const Vector3d heading = r.pose.linear().col(0), initial_heading = initial.linear().col(0);
  EXPECT_NEAR(std::atan2(heading.y(), heading.x()),
              std::atan2(initial_heading.y(), initial_heading.x()), 0.05 * kDeg);

  // Asking for more observed directions rejects the same solution.
  TsdfIcpConfig strict;
  strict.min_constrained_directions = 4;
  const TsdfIcpResult s = TsdfIcp(layer, strict).align(scan, initial);
  EXPECT_FALSE(s.accepted);
  EXPECT_EQ(s.status, TsdfIcpResult::Status::kDegenerate);
  EXPECT_TRUE(s.pose.isApprox(initial));
  EXPECT_NE(s.reason.find("observed"), std::string::npos) << s.reason;
}

TEST(TsdfIcp, PoorSolutionsAreRejectedAndKeepTheInitialPose) {
  const Room room;
  TsdfLayer layer(0.15f, 16);
  buildRoom(&layer, room);
  const Isometry3d truth = pose({0.5, 0.5, 1.4}, 0.3);
  const std::vector<Vector3f> scan = scanRoom(room, truth, 11);
  const Isometry3d initial = pose({0.2, -0.15, 0.1}, 1.0 * kDeg) * truth;

  // Too few points in the sweep.
  const TsdfIcp icp(layer, TsdfIcpConfig());
  const std::vector<Vector3f> few(scan.begin(), scan.begin() + 50);
  TsdfIcpResult r = icp.align(few, initial);
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kTooFewPoints);
  EXPECT_FALSE(r.accepted);
  EXPECT_TRUE(r.pose.isApprox(initial));
  EXPECT_NE(r.reason.find("50"), std::string::npos) << r.reason;

  // An empty map matches nothing.
  const TsdfLayer empty(0.15f, 16);
  r = TsdfIcp(empty, TsdfIcpConfig()).align(scan, initial);
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kTooFewPoints);
  EXPECT_EQ(r.matched_before, 0u);

  // Far from the map (a sweep placed 20 m away): nothing to match either.
  r = icp.align(scan, pose({20, 0, 0}, 0) * truth);
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kTooFewPoints);

  // A step beyond the limits.
  TsdfIcpConfig tight;
  tight.max_translation_step = 0.1;
  r = TsdfIcp(layer, tight).align(scan, initial);
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kStepTooLarge) << r.reason;
  EXPECT_TRUE(r.pose.isApprox(initial));
  EXPECT_LT((r.solution.translation() - truth.translation()).norm(), 0.03);

  // A sweep whose points mostly lie where the map has nothing (a wall 20 m
  // beyond the room, five times as many points as the room gives).
  std::vector<Vector3f> mostly_new = scan;
  const Eigen::Isometry3f sensor_T_world = truth.inverse().cast<float>();
  for (size_t i = 0; i < 5 * scan.size(); ++i) {
    const float u = static_cast<float>(i % 200) * 0.05f, v = static_cast<float>(i / 200) * 0.02f;
    mostly_new.push_back(sensor_T_world * Vector3f(25.0f, -5.0f + u, v));
  }
  r = icp.align(mostly_new, initial);
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kTooFewInliers) << r.reason;
  EXPECT_TRUE(r.pose.isApprox(initial));
  EXPECT_NE(r.reason.find("inlier fraction"), std::string::npos) << r.reason;
}

TEST(TsdfIcp, BadConfigurationsAndPosesThrow) {
  const TsdfLayer layer(0.1f, 8);
  TsdfIcpConfig c;
  c.iterations = 0;
  EXPECT_THROW(TsdfIcp(layer, c), std::invalid_argument);
  c = TsdfIcpConfig();
  c.max_range = c.min_range;
  EXPECT_THROW(TsdfIcp(layer, c), std::invalid_argument);
  c = TsdfIcpConfig();
  c.min_inlier_fraction = 1.5;
  EXPECT_THROW(TsdfIcp(layer, c), std::invalid_argument);
  c = TsdfIcpConfig();
  c.robust_scale = NAN;
  EXPECT_THROW(TsdfIcp(layer, c), std::invalid_argument);
  c = TsdfIcpConfig();
  c.min_constrained_directions = 7;
  EXPECT_THROW(TsdfIcp(layer, c), std::invalid_argument);
  const TsdfIcp icp(layer, TsdfIcpConfig());
  Isometry3d bad = Isometry3d::Identity();
  bad.translation().x() = NAN;
  EXPECT_THROW(icp.align(std::vector<Vector3f>{Vector3f(1, 0, 0)}, bad), std::invalid_argument);
  // Non-finite points are skipped.
  const TsdfIcpResult r =
      icp.align(std::vector<Vector3f>(10, Vector3f(NAN, 0, 0)), Isometry3d::Identity());
  EXPECT_EQ(r.points, 0u);
  EXPECT_EQ(r.status, TsdfIcpResult::Status::kTooFewPoints);
}

TEST(IcpCorrection, ComposesAsHandComputed) {
  IcpCorrection c;
  EXPECT_TRUE(c.correction().isApprox(Isometry3d::Identity()));
  // Odometry: 1 m along x, turned 90 degrees left. ICP: the body is 0.5 m
  // further along world y. correction = world_T_x * odom_T_x^-1 = a 0.5 m shift in y.
  const Isometry3d odom = pose({1, 0, 0}, M_PI / 2);
  c.update(odom, pose({1, 0.5, 0}, M_PI / 2));
  EXPECT_TRUE(c.correction().isApprox(pose({0, 0.5, 0}, 0.0)));
  // A later odometry pose 2 m along x maps to (2, 0.5, 0).
  EXPECT_TRUE(c.apply(pose({2, 0, 0}, 0.3)).isApprox(pose({2, 0.5, 0}, 0.3)));

  // ICP finds the body turned 90 degrees more about the world origin:
  // world_T_x = Rz(90) * odom_T_x, so correction = Rz(90) and
  // (1, 0, 0) in odom maps to (0, 1, 0).
  c.update(odom, pose({0, 1, 0}, M_PI));
  EXPECT_TRUE(c.correction().isApprox(pose({0, 0, 0}, M_PI / 2)));
  EXPECT_TRUE(c.apply(pose({3, 0, 0}, 0.0)).isApprox(pose({0, 3, 0}, M_PI / 2)));

  // Results: a rejected one is counted and leaves the correction alone.
  TsdfIcpResult accepted;
  accepted.accepted = true;
  accepted.status = TsdfIcpResult::Status::kAccepted;
  accepted.pose = pose({5, 5, 0}, 0.0);
  TsdfIcpResult rejected;
  rejected.status = TsdfIcpResult::Status::kDegenerate;
  rejected.pose = pose({-9, 0, 0}, 0.0);
  const Isometry3d before = c.correction();
  EXPECT_FALSE(c.update(rejected, pose({1, 1, 0}, 0.0)));
  EXPECT_TRUE(c.correction().isApprox(before));
  EXPECT_TRUE(c.update(accepted, pose({1, 1, 0}, 0.0)));
  EXPECT_TRUE(c.correction().isApprox(pose({4, 4, 0}, 0.0)));
  EXPECT_EQ(c.accepted(), 1u);
  EXPECT_EQ(c.rejected(), 1u);
  EXPECT_EQ(c.count(TsdfIcpResult::Status::kDegenerate), 1u);
  EXPECT_EQ(c.summary(), "1 accepted, 1 rejected (1 degenerate)");
  c.reset();
  EXPECT_TRUE(c.correction().isApprox(Isometry3d::Identity()));
  EXPECT_EQ(c.summary(), "0 accepted, 0 rejected");
}

TEST(TsdfIcpDrift, CorrectsADriftingTrajectoryAlongTheHull) {
  // The simulated LiDAR (32 x 512) flies 6 m along the starboard side of the
  // ship, 8 m off and 4 m above the water, for 3 s; the structure holds still.
  // The odometry drifts by 0.18 m/s and 0.3 deg/s from the eleventh sweep on,
  // when ICP starts (the map has 10 sweeps).
  const sim::HullWorldConfig hull;
  const sim::World world = sim::makeHullWorld(hull);
  sim::RayCaster caster(world);
  caster.setState(world.earth_T_hull, world.water_level);
  sim::LidarConfig lc;
  lc.rows = 32;
  lc.columns = 512;
  const sim::LidarSimulator lidar(caster, lc);
  const double t0 = 100.0, speed = 2.0;
  // 8.02 m outside the shell at midships (the marker, the origin of `hull`,
  // stands on a bracket off it), 4 m above the water, facing the hull (+y).
  const double shell = -sim::hullHalfBreadth(hull, 0.0, 1.5) - 8.02;
  const Isometry3d earth_T_start =
      world.earth_T_hull *
      pose({25.0, shell - world.earth_T_hull.translation().y(), 2.5}, M_PI / 2);
  auto truth = [&](double t) {
    return earth_T_start * pose({0.0, -speed * (t - t0), 0.0}, 0.0);  // +x in hull is -y here
  };
  const Vector3d drift_velocity(0.12, -0.1, 0.08);  // 0.18 m/s
  const double drift_yaw_rate = 0.3 * kDeg;
  // odom_T_sensor = drift(t) * earth_T_sensor(t), the odom frame = earth.
  const double drift_start = t0 + 1.0;
  auto drifting = [&](double t) {
    const double dt = std::max(0.0, t - drift_start);
    return pose(drift_velocity * dt, drift_yaw_rate * dt) * truth(t);
  };

  // The normal of the hull's side in `earth` (the sensor faces it).
  const Vector3d normal = world.earth_T_hull.linear() * Vector3d::UnitY();
  struct Errors {
    double drift = 0.0, corrected = 0.0, last = 0.0;    ///< mean and last, m
    double drift_across = 0.0, corrected_across = 0.0;  ///< along the side's normal
    size_t accepted = 0, integrated = 0;
  };
  auto fly = [&](const IntegratorConfig& config) {
    TsdfLayer layer(0.15f, 16);
    TsdfIntegrator integrator(&layer, config);
    const TsdfIcp icp(layer, TsdfIcpConfig());
    IcpCorrection correction;
    Errors e;
    const int sweeps = 30;
    for (int k = 0; k < sweeps; ++k) {
      const double stamp = t0 + 0.1 * k;
      const common::PointCloud sweep = lidar.sweep(stamp, truth, 1000 + k);
      const IcpIntegrationResult r =
          integrateWithIcp(sweep, drifting, &icp, &correction, &integrator);
      EXPECT_EQ(r.icp_run, k >= 10);
      const Vector3d d = drifting(stamp).translation() - truth(stamp).translation();
      const Vector3d c = r.world_T_sensor.translation() - truth(stamp).translation();
      e.drift += d.norm() / sweeps;
      e.corrected += c.norm() / sweeps;
      e.drift_across += std::abs(d.dot(normal)) / sweeps;
      e.corrected_across += std::abs(c.dot(normal)) / sweeps;
      e.last = c.norm();
    }
    std::printf(
        "mean error: drifting %.3f m, corrected %.3f m (last %.3f m); off the side "
        "%.3f -> %.3f m; ICP %s\n",
        e.drift, e.corrected, e.last, e.drift_across, e.corrected_across,
        correction.summary().c_str());
    e.accepted = correction.accepted();
    e.integrated = correction.integratedSweeps();
    return e;
  };
  IntegratorConfig ic;
  ic.height_threshold = -100.0f;
  // Distances along the rays (IntegratorConfig's default).
  const Errors projective = fly(ic);
  EXPECT_GT(projective.drift, 0.1);
  EXPECT_LT(projective.corrected, 0.3 * projective.drift);
  EXPECT_LT(projective.last, 0.07);
  EXPECT_GT(projective.accepted, 15u);
  EXPECT_EQ(projective.integrated, 30u);
  EXPECT_LT(projective.corrected_across, 0.3 * projective.drift_across);
  // Distances along the normals (the LiDAR tools' default): the flat side does
  // not constrain the motion along itself (along the hull, up and down); the
  // drift off it is removed, and the error halves.
  IntegratorConfig lidar_config = IntegratorConfig::forLidar();
  lidar_config.height_threshold = -100.0f;
  const Errors normals = fly(lidar_config);
  EXPECT_GT(normals.drift_across, 0.02);
  EXPECT_LT(normals.corrected_across, 0.2 * normals.drift_across);
  EXPECT_LT(normals.corrected, 0.6 * normals.drift);
  EXPECT_GT(normals.accepted, 15u);
  EXPECT_EQ(normals.integrated, 30u);

  // Without ICP the same call follows the odometry exactly.
  TsdfLayer plain(0.15f, 16);
  TsdfIntegrator plain_integrator(&plain, ic);
  IcpCorrection none;
  const common::PointCloud sweep = lidar.sweep(t0, truth, 1000);
  const IcpIntegrationResult r =
      integrateWithIcp(sweep, drifting, nullptr, &none, &plain_integrator);
  EXPECT_FALSE(r.icp_run);
  EXPECT_TRUE(r.world_T_sensor.isApprox(drifting(t0)));
  EXPECT_GT(r.stats.integrated, 1000u);
}
