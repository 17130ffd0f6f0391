#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/io.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"
#include "test_support.h"

using namespace hull_modelling;
using namespace hull_modelling::tsdf;
using Eigen::Vector3f;

namespace {

// Ray distance to the first hit of an analytic surface, if any.
using HitFunction = std::function<std::optional<float>(const Vector3f&, const Vector3f&)>;
// Signed distance of a point to the analytic surface.
using SdfFunction = std::function<float(const Vector3f&)>;

// Returns flatter than this are lost, as by the simulated LiDAR (1.45 rad). Where
// a cut like this ends a view's rays on a surface, the voxels at the border see
// rays on one side only and their projective distance is off by up to (voxel
// offset from the ray) x tan(incidence); at grazing incidence the rays are too
// sparse there to matter.
const float kMaxIncidence = 1.45f;

struct Scan {
  Eigen::Isometry3f world_T_sensor;
  std::vector<Vector3f> points;  // sensor frame
};

// A sensor at `origin` with its x axis towards `target`, casting a grid of rays
// within `half_angle` of its axis, every `step` radians.
Scan scanTowards(const Vector3f& origin, const Vector3f& target, float half_angle, float step,
                 const HitFunction& hit) {
  const Vector3f x = (target - origin).normalized();
  const Vector3f helper = std::abs(x.z()) < 0.9f ? Vector3f::UnitZ() : Vector3f::UnitY();
  const Vector3f y = helper.cross(x).normalized();
  const Vector3f z = x.cross(y);
  Scan scan;
  scan.world_T_sensor = Eigen::Isometry3f::Identity();
  scan.world_T_sensor.linear() << x, y, z;
  scan.world_T_sensor.translation() = origin;
  for (float a = -half_angle; a <= half_angle; a += step) {
    for (float b = -half_angle; b <= half_angle; b += step) {
      const Vector3f d_sensor = Vector3f(1.0f, std::tan(a), std::tan(b)).normalized();
      const Vector3f d_world = scan.world_T_sensor.linear() * d_sensor;
      const std::optional<float> t = hit(origin, d_world);
      if (t) scan.points.push_back(d_sensor * *t);
    }
  }
  return scan;
}

struct Sphere {
  Vector3f centre;
  float radius;
  std::optional<float> hit(const Vector3f& o, const Vector3f& d) const {
    const Vector3f oc = o - centre;
    const float b = d.dot(oc);
    const float disc = b * b - (oc.squaredNorm() - radius * radius);
    if (disc < 0.0f) return std::nullopt;
    const float t = -b - std::sqrt(disc);
    if (t <= 0.0f) return std::nullopt;
    const Vector3f n = (o + t * d - centre) / radius;
    if (-d.dot(n) < std::cos(kMaxIncidence)) return std::nullopt;
    return t;
  }
  float sdf(const Vector3f& p) const { return (p - centre).norm() - radius; }
};

struct Plane {
  Vector3f normal;  // unit, pointing to the sensors
  float offset;     // normal . p = offset on the plane
  std::optional<float> hit(const Vector3f& o, const Vector3f& d) const {
    const float nd = normal.dot(d);
    if (-nd < std::cos(kMaxIncidence)) return std::nullopt;
    const float t = (offset - normal.dot(o)) / nd;
    if (t <= 0.0f) return std::nullopt;
    return t;
  }
  float sdf(const Vector3f& p) const { return normal.dot(p) - offset; }
};

struct Box {
  Vector3f lo, hi;
  std::optional<float> hit(const Vector3f& o, const Vector3f& d) const {
    float t_near = -std::numeric_limits<float>::infinity();
    float t_far = std::numeric_limits<float>::infinity();
    int axis = -1;
    for (int k = 0; k < 3; ++k) {
      if (d[k] == 0.0f) {
        if (o[k] < lo[k] || o[k] > hi[k]) return std::nullopt;
        continue;
      }
      const float t1 = (lo[k] - o[k]) / d[k];
      const float t2 = (hi[k] - o[k]) / d[k];
      if (std::min(t1, t2) > t_near) {
        t_near = std::min(t1, t2);
        axis = k;
      }
      t_far = std::min(t_far, std::max(t1, t2));
    }
    if (axis < 0 || t_near > t_far || t_near <= 0.0f) return std::nullopt;
    if (std::abs(d[axis]) < std::cos(kMaxIncidence)) return std::nullopt;
    return t_near;
  }
  float sdf(const Vector3f& p) const {
    const Vector3f c = 0.5f * (lo + hi);
    const Vector3f h = 0.5f * (hi - lo);
    const Vector3f q = (p - c).cwiseAbs() - h;
    return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f);
  }
  // Distance to the nearest edge of the box.
  float edgeDistance(const Vector3f& p) const {
    float best = std::numeric_limits<float>::infinity();
    const Vector3f c = 0.5f * (lo + hi);
    const Vector3f h = 0.5f * (hi - lo);
    const Vector3f q = (p - c).cwiseAbs();
    for (int k = 0; k < 3; ++k) {
      // Edges parallel to axis k: the other two coordinates at the faces.
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      const float along = std::max(0.0f, q[k] - h[k]);
      const float di = q[i] - h[i], dj = q[j] - h[j];
      best = std::min(best, std::sqrt(along * along + di * di + dj * dj));
    }
    return best;
  }
};

IntegratorConfig testConfig(int threads = 2) {
  IntegratorConfig config;
  config.height_threshold = -std::numeric_limits<float>::infinity();
  config.threads = threads;
  return config;
}

struct CrossingStats {
  size_t count = 0;
  float max_error = 0.0f;
  double mean_error = 0.0;
};

// Zero crossings of the TSDF along each axis, between neighbours of opposite
// sign that both have weight, placed by linear interpolation; `keep` selects
// which crossings are checked.
CrossingStats zeroCrossings(const TsdfLayer& layer, const SdfFunction& truth,
                            const std::function<bool(const Vector3f&)>& keep = nullptr) {
  CrossingStats s;
  const int n = layer.voxelsPerSide();
  for (const Index3& b : layer.blockIndices()) {
    const Block* block = layer.block(b);
    for (int z = 0; z < n; ++z) {
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          const TsdfVoxel& v = block->voxel(Index3(x, y, z));
          if (v.weight <= 0.0f) continue;
          const Index3 g = b * n + Index3(x, y, z);
          for (int k = 0; k < 3; ++k) {
            const TsdfVoxel* nb = layer.voxel(g + Index3::Unit(k));
            if (nb == nullptr || nb->weight <= 0.0f) continue;
            if ((v.distance >= 0.0f) == (nb->distance >= 0.0f)) continue;
            const float s01 = v.distance / (v.distance - nb->distance);
            const Vector3f p = layer.voxelCentre(g) + Vector3f::Unit(k) * (s01 * layer.voxelSize());
            if (keep && !keep(p)) continue;
            const float e = std::abs(truth(p));
            ++s.count;
            s.max_error = std::max(s.max_error, e);
            s.mean_error += e;
          }
        }
      }
    }
  }
  if (s.count > 0) s.mean_error /= s.count;
  return s;
}

std::vector<Scan> sphereScans(const Sphere& sphere) {
  std::vector<Scan> scans;
  // Around it, alternately above and below, and over both poles.
  std::vector<Vector3f> offsets;
  for (int i = 0; i < 8; ++i) {
    const float a = 2.0f * static_cast<float>(M_PI) * i / 8.0f + 0.1f;
    offsets.emplace_back(5.0f * std::cos(a), 5.0f * std::sin(a), (i % 2 == 0) ? 1.5f : -1.5f);
  }
  offsets.emplace_back(0.3f, -0.2f, 5.0f);
  offsets.emplace_back(-0.2f, 0.4f, -5.0f);
  for (const Vector3f& offset : offsets) {
    scans.push_back(
        scanTowards(sphere.centre + offset, sphere.centre, 0.5f, 0.004f,
                    [&](const Vector3f& o, const Vector3f& d) { return sphere.hit(o, d); }));
  }
  return scans;
}

void integrateAll(TsdfIntegrator* integrator, const std::vector<Scan>& scans) {
  for (const Scan& s : scans) integrator->integrate(s.world_T_sensor, s.points);
}

bool sameLayers(const TsdfLayer& a, const TsdfLayer& b) {
  if (a.voxelSize() != b.voxelSize() || a.voxelsPerSide() != b.voxelsPerSide() ||
      a.blockCount() != b.blockCount()) {
    return false;
  }
  for (const Index3& index : a.blockIndices()) {
    const Block* x = a.block(index);
    const Block* y = b.block(index);
    if (y == nullptr || x->updated.bits() != y->updated.bits()) return false;
    for (size_t i = 0; i < x->voxels().size(); ++i) {
      const TsdfVoxel& u = x->voxels()[i];
      const TsdfVoxel& v = y->voxels()[i];
      if (std::memcmp(&u.distance, &v.distance, sizeof(float)) != 0 ||
          std::memcmp(&u.weight, &v.weight, sizeof(float)) != 0 ||
          std::memcmp(&u.intensity, &v.intensity, sizeof(float)) != 0 || u.r != v.r || u.g != v.g ||
          u.b != v.b) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace

TEST(TsdfIntegrator, SphereZeroCrossingsLieWithinAQuarterVoxel) {
  const Sphere sphere{Vector3f(0.013f, -0.021f, 0.034f), 2.0f};
  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, testConfig());
  integrateAll(&integrator, sphereScans(sphere));
  const CrossingStats s = zeroCrossings(layer, [&](const Vector3f& p) { return sphere.sdf(p); });
  // Crossings all around the sphere: its area over a voxel face, three axes.
  EXPECT_GT(s.count, 3000u);
  EXPECT_LT(s.max_error, 0.25f * layer.voxelSize());
  EXPECT_LT(s.mean_error, 0.05 * layer.voxelSize());
}

TEST(TsdfIntegrator, PlaneZeroCrossingsLieWithinAQuarterVoxel) {
  const Plane plane{Vector3f(0.1f, 0.05f, 1.0f).normalized(), 0.123f};
  TsdfLayer layer(0.15f, 16);
  TsdfIntegrator integrator(&layer, testConfig());
  // Three views looking down; their footprints overlap around (0.1, 0.3).
  for (const Vector3f& origin :
       {Vector3f(0.0f, 0.0f, 3.0f), Vector3f(0.8f, 0.4f, 2.5f), Vector3f(-0.6f, 0.7f, 3.5f)}) {
    const Scan scan =
        scanTowards(origin, origin - Vector3f(0.3f, -0.2f, 3.0f), 0.6f, 0.003f,
                    [&](const Vector3f& o, const Vector3f& d) { return plane.hit(o, d); });
    integrator.integrate(scan.world_T_sensor, scan.points);
  }
  // The borders of the views are left out: there a voxel sees the rays of a view
  // on one side only, and its projective distance is off by up to a third of a
  // voxel at these incidences.
  const CrossingStats s = zeroCrossings(
      layer, [&](const Vector3f& p) { return plane.sdf(p); },
      [](const Vector3f& p) { return std::hypot(p.x() - 0.1f, p.y() - 0.3f) < 1.0f; });
  EXPECT_GT(s.count, 100u);
  EXPECT_LT(s.max_error, 0.25f * layer.voxelSize());
}

TEST(TsdfIntegrator, BoxZeroCrossingsLieWithinAQuarterVoxel) {
  const Box box{Vector3f(-1.47f, -0.93f, 0.07f), Vector3f(1.52f, 1.04f, 1.61f)};
  TsdfLayer layer(0.1f, 8);
  IntegratorConfig config = testConfig();
  TsdfIntegrator integrator(&layer, config);
  const Vector3f centre = 0.5f * (box.lo + box.hi);
  for (int i = 0; i < 8; ++i) {
    const float a = 2.0f * static_cast<float>(M_PI) * i / 8.0f + 0.3f;
    const Vector3f origin = centre + Vector3f(5.0f * std::cos(a), 5.0f * std::sin(a), 2.5f);
    const Scan scan =
        scanTowards(origin, centre, 0.6f, 0.004f,
                    [&](const Vector3f& o, const Vector3f& d) { return box.hit(o, d); });
    integrator.integrate(scan.world_T_sensor, scan.points);
  }
  // Near an edge a ray may leave the box through the next face within the band,
  // where the projective distance is not the Euclidean one: the faces are
  // checked away from the edges by more than the truncation distance.
  const float margin = integrator.truncationDistance();
  const CrossingStats s = zeroCrossings(
      layer, [&](const Vector3f& p) { return box.sdf(p); },
      [&](const Vector3f& p) { return box.edgeDistance(p) > margin; });
  EXPECT_GT(s.count, 600u);
  EXPECT_LT(s.max_error, 0.25f * layer.voxelSize());
}

TEST(TsdfIntegrator, WeightedAverageOfTwoMeasurementsMatchesHandComputation) {
  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, testConfig(1));
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translation() = Vector3f(0.05f, 0.05f, 0.05f);  // rays through the voxel centres
  integrator.integrate(pose, {Vector3f(1.95f, 0.0f, 0.0f)});
  integrator.integrate(pose, {Vector3f(2.05f, 0.0f, 0.0f)});
  const double w1 = 1.0 / (1.95 * 1.95), w2 = 1.0 / (2.05 * 2.05);

  // In front: centre x = 1.85, 0.15 m and 0.25 m before the two surfaces.
  const TsdfVoxel* front = layer.voxel(Index3(18, 0, 0));
  ASSERT_NE(front, nullptr);
  EXPECT_NEAR(front->distance, (w1 * 0.15 + w2 * 0.25) / (w1 + w2), 1e-5);
  EXPECT_NEAR(front->weight, w1 + w2, 1e-6);

  // Behind: centre x = 2.15, 0.15 m behind the first surface (weight dropped off
  // by (0.35 - 0.15) / (0.35 - 0.1)) and 0.05 m behind the second (full weight).
  const TsdfVoxel* behind = layer.voxel(Index3(21, 0, 0));
  ASSERT_NE(behind, nullptr);
  const double w1b = w1 * 0.8;
  EXPECT_NEAR(behind->distance, (w1b * -0.15 + w2 * -0.05) / (w1b + w2), 1e-5);
  EXPECT_NEAR(behind->weight, w1b + w2, 1e-6);

  // Far in front the distance is truncated at 3.5 voxels.
  const TsdfVoxel* truncated = layer.voxel(Index3(16, 0, 0));
  ASSERT_NE(truncated, nullptr);
  EXPECT_NEAR(truncated->distance, (w1 * 0.35 + w2 * 0.35) / (w1 + w2), 1e-6);
  EXPECT_NE(layer.block(Index3(2, 0, 0)), nullptr);
  EXPECT_EQ(layer.block(Index3(2, 0, 0))->updated.bits(), kAllConsumers);
  // Off the ray nothing changes.
  EXPECT_EQ(layer.voxel(Index3(18, 1, 0))->weight, 0.0f);
}

TEST(TsdfIntegrator, WeightIsCappedAndColourAndIntensityAreFused) {
  TsdfLayer layer(0.1f, 8);
  IntegratorConfig config = testConfig(1);
  config.max_weight = 0.3f;
  TsdfIntegrator integrator(&layer, config);
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translation() = Vector3f(0.05f, 0.05f, 0.05f);
  const std::vector<float> i1{10.0f}, i2{20.0f};
  const std::vector<common::Rgb> c1{{200, 0, 100}}, c2{{100, 50, 100}};
  integrator.integrate(pose, {Vector3f(1.95f, 0.0f, 0.0f)}, &i1, &c1);
  integrator.integrate(pose, {Vector3f(2.05f, 0.0f, 0.0f)}, &i2, &c2);
  const double w1 = 1.0 / (1.95 * 1.95), w2 = 1.0 / (2.05 * 2.05);
  const TsdfVoxel* v = layer.voxel(Index3(18, 0, 0));
  ASSERT_NE(v, nullptr);
  EXPECT_FLOAT_EQ(v->weight, 0.3f);  // w1 + w2 = 0.50 is capped
  EXPECT_NEAR(v->intensity, (w1 * 10.0 + w2 * 20.0) / (w1 + w2), 1e-4);
  EXPECT_EQ(v->r, static_cast<int>(std::lround((w1 * 200 + w2 * 100) / (w1 + w2))));
  EXPECT_EQ(v->g, static_cast<int>(std::lround(w2 * 50 / (w1 + w2))));
  EXPECT_EQ(v->b, 100);
  // A third measurement averages against the capped weight.
  integrator.integrate(pose, {Vector3f(1.95f, 0.0f, 0.0f)});
  const double d2 = (w1 * 0.15 + w2 * 0.25) / (w1 + w2);
  EXPECT_NEAR(v->distance, (0.3 * d2 + w1 * 0.15) / (0.3 + w1), 1e-5);
  EXPECT_FLOAT_EQ(v->weight, 0.3f);
}

TEST(TsdfIntegrator, NothingIsIntegratedUntilTheSensorClimbsAboveTheHeightThreshold) {
  TsdfLayer layer(0.1f, 8);
  IntegratorConfig config;  // height threshold 1.5 m
  TsdfIntegrator integrator(&layer, config);
  const std::vector<Vector3f> points{Vector3f(3.0f, 0.0f, 0.0f), Vector3f(3.0f, 1.0f, 0.0f)};
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translation().z() = 1.0f;
  IntegrationStats s = integrator.integrate(pose, points);
  EXPECT_FALSE(integrator.integrationStarted());
  EXPECT_EQ(s.skipped_below_height, 2u);
  EXPECT_EQ(s.integrated, 0u);
  EXPECT_EQ(layer.blockCount(), 0u);

  pose.translation().z() = 1.6f;
  s = integrator.integrate(pose, points);
  EXPECT_TRUE(integrator.integrationStarted());
  EXPECT_EQ(s.integrated, 2u);
  EXPECT_GT(layer.blockCount(), 0u);

  // Once started, integration goes on below the threshold too.
  pose.translation().z() = 0.5f;
  s = integrator.integrate(pose, points);
  EXPECT_EQ(s.integrated, 2u);
  EXPECT_EQ(s.skipped_below_height, 0u);
  integrator.reset();
  EXPECT_FALSE(integrator.integrationStarted());
}

TEST(TsdfIntegrator, InvalidTooCloseAndTooFarPointsAreSkippedAndCounted) {
  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, testConfig());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<Vector3f> points{Vector3f(nan, 0.0f, 0.0f),   Vector3f(inf, 1.0f, 0.0f),
                                     Vector3f(0.3f, 0.2f, 0.1f),  Vector3f(0.0f, 0.0f, 0.0f),
                                     Vector3f(60.0f, 0.0f, 0.0f), Vector3f(0.0f, 5.0f, 0.0f)};
  const IntegrationStats s = integrator.integrate(Eigen::Isometry3f::Identity(), points);
  EXPECT_EQ(s.points, 6u);
  EXPECT_EQ(s.skipped_invalid, 2u);
  EXPECT_EQ(s.skipped_too_close, 2u);
  EXPECT_EQ(s.skipped_too_far, 1u);
  EXPECT_EQ(s.integrated, 1u);
  // Only the ray to (0, 5, 0) left voxels, all within the band around it.
  for (const Index3& b : layer.blockIndices()) {
    const Block* block = layer.block(b);
    for (int i = 0; i < 512; ++i) {
      const TsdfVoxel& v = block->voxels()[i];
      if (v.weight <= 0.0f) continue;
      const Index3 g = b * 8 + Index3(i % 8, (i / 8) % 8, i / 64);
      const Vector3f c = layer.voxelCentre(g);
      EXPECT_LT(std::abs(c.y() - 5.0f), 0.35f + 0.1f);
      EXPECT_LT(std::hypot(c.x(), c.z()), 0.1f);
    }
  }
  EXPECT_THROW(
      {
        const std::vector<float> short_intensity{1.0f};
        integrator.integrate(Eigen::Isometry3f::Identity(), points, &short_intensity);
      },
      std::invalid_argument);
}

TEST(TsdfIntegrator, CarvingUpdatesTheWholeRayOnlyWhenAskedFor) {
  const Plane wall{Vector3f(-1.0f, 0.0f, 0.0f), -5.0f};  // x = 5, facing the origin
  const Scan scan =
      scanTowards(Vector3f(0.0f, 0.0f, 0.0f), Vector3f(5.0f, 0.0f, 0.0f), 0.1f, 0.01f,
                  [&](const Vector3f& o, const Vector3f& d) { return wall.hit(o, d); });
  const Index3 far_in_front(20, 0, 0);  // centre x = 2.05, 2.95 m before the wall
  {
    TsdfLayer layer(0.1f, 8);
    TsdfIntegrator integrator(&layer, testConfig());
    integrator.integrate(scan.world_T_sensor, scan.points);
    EXPECT_EQ(layer.voxel(far_in_front), nullptr);
    EXPECT_EQ(layer.block(Index3(1, 0, 0)), nullptr);
    ASSERT_NE(layer.voxel(Index3(49, 0, 0)), nullptr);
    EXPECT_GT(layer.voxel(Index3(49, 0, 0))->weight, 0.0f);
  }
  {
    TsdfLayer layer(0.1f, 8);
    IntegratorConfig config = testConfig();
    config.carve_free_space = true;
    TsdfIntegrator integrator(&layer, config);
    integrator.integrate(scan.world_T_sensor, scan.points);
    const TsdfVoxel* v = layer.voxel(far_in_front);
    ASSERT_NE(v, nullptr);
    EXPECT_GT(v->weight, 0.0f);
    EXPECT_FLOAT_EQ(v->distance, integrator.truncationDistance());
    EXPECT_FLOAT_EQ(integrator.truncationDistance(), 0.35f);
  }
}

TEST(TsdfIntegrator, ResultDoesNotDependOnTheThreadCount) {
  const Sphere sphere{Vector3f(0.3f, 0.1f, 0.2f), 2.0f};
  const std::vector<Scan> scans = sphereScans(sphere);
  TsdfLayer one(0.1f, 8), two(0.1f, 8), three(0.1f, 8);
  TsdfIntegrator i1(&one, testConfig(1)), i2(&two, testConfig(2)), i3(&three, testConfig(3));
  integrateAll(&i1, scans);
  integrateAll(&i2, scans);
  integrateAll(&i3, scans);
  EXPECT_GT(one.blockCount(), 100u);
  EXPECT_TRUE(sameLayers(one, two));
  EXPECT_TRUE(sameLayers(one, three));
}

namespace {

// A sweep of a wall at x = 5 (sensor frame at rest) taken by a sensor moving
// towards it at 1.5 m/s and turning at 0.5 rad/s; 64 rows x 512 columns, column
// c fired at c / 512 * 0.1 s.
struct MovingSweep {
  double stamp = 100.0;
  common::Trajectory trajectory;  // world_T_base at 100 Hz
  Eigen::Isometry3d base_T_sensor = Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 0.1));
  common::PointCloud sweep;
  std::vector<Vector3f> world_points;

  static Eigen::Isometry3d basePose(double t) {
    const double s = t - 100.0;
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(1.5 * s, 0.0, 2.0);
    p.linear() = Eigen::AngleAxisd(0.5 * s, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return p;
  }

  MovingSweep() {
    for (int i = -10; i <= 30; ++i) {
      const double t = stamp + 0.01 * i;
      trajectory.push_back(common::StampedPose::fromTransform(t, basePose(t)));
    }
    const int rows = 64, columns = 512;
    sweep.stamp = stamp;
    sweep.frame_id = "mav/os_sensor";
    sweep.width = columns;
    sweep.height = rows;
    sweep.points.resize(rows * columns);
    sweep.time.resize(rows * columns);
    world_points.resize(rows * columns);
    const Plane wall{Vector3f(-1.0f, 0.0f, 0.0f), -5.0f};
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < columns; ++c) {
        const size_t i = static_cast<size_t>(r) * columns + c;
        const double t = 0.1 * c / columns;
        const Eigen::Isometry3d world_T_sensor = basePose(stamp + t) * base_T_sensor;
        const float az = -0.35f + 0.7f * c / columns;
        const float el = -0.3f + 0.6f * r / rows;
        const Vector3f d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        const Eigen::Isometry3f pose = world_T_sensor.cast<float>();
        const std::optional<float> hit = wall.hit(pose.translation(), pose.linear() * d);
        sweep.time[i] = t;
        if (!hit || (r == 3 && c % 7 == 0)) {
          sweep.points[i] = Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
          world_points[i] = sweep.points[i];
        } else {
          sweep.points[i] = d * *hit;
          world_points[i] = pose * sweep.points[i];
        }
      }
    }
  }
};

}  // namespace

TEST(Deskew, PointsMoveToTheSensorFrameAtTheStamp) {
  const MovingSweep m;
  size_t calls = 0;
  const SensorPoseFunction truth = trajectoryPoseFunction(m.trajectory, m.base_T_sensor);
  const SensorPoseFunction counted = [&](double t) {
    ++calls;
    return truth(t);
  };
  const common::PointCloud out = deskewSweep(m.sweep, counted);
  EXPECT_EQ(calls, 1u + m.sweep.width);  // the stamp, then once per column
  ASSERT_EQ(out.size(), m.sweep.size());
  const Eigen::Isometry3f sensor_T_world =
      (MovingSweep::basePose(m.stamp) * m.base_T_sensor).inverse().cast<float>();
  size_t valid = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    if (!m.sweep.isValid(i)) {
      EXPECT_FALSE(out.isValid(i));
      continue;
    }
    ++valid;
    // Linear motion and a constant turn rate: interpolation is exact up to slerp.
    EXPECT_LT((out.points[i] - sensor_T_world * m.world_points[i]).norm(), 2e-3f) << i;
  }
  EXPECT_GT(valid, 5000u);
  EXPECT_EQ(out.time, m.sweep.time);

  // No time attribute: nothing to do.
  common::PointCloud untimed = m.sweep;
  untimed.time.clear();
  const common::PointCloud same = deskewSweep(untimed, truth);
  EXPECT_EQ(same.points[1000], untimed.points[1000]);
  // Times outside the trajectory are reported.
  common::Trajectory short_trajectory(
      {m.trajectory.poses().begin(), m.trajectory.poses().begin() + 12});
  EXPECT_THROW(deskewSweep(m.sweep, trajectoryPoseFunction(short_trajectory, m.base_T_sensor)),
               common::Error);
  common::PointCloud bad = m.sweep;
  bad.time.pop_back();
  EXPECT_THROW(deskewSweep(bad, truth), common::FormatError);
}

TEST(Deskew, IntegratedSweepOfAMovingSensorGivesASharpWall) {
  const MovingSweep m;
  const SensorPoseFunction pose = trajectoryPoseFunction(m.trajectory, m.base_T_sensor);
  const Plane wall{Vector3f(-1.0f, 0.0f, 0.0f), -5.0f};
  const SdfFunction truth = [&](const Vector3f& p) { return wall.sdf(p); };

  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, IntegratorConfig());  // the sensor starts at 2.1 m
  const IntegrationStats s = integrator.integrateSweep(m.sweep, pose);
  EXPECT_TRUE(integrator.integrationStarted());
  EXPECT_EQ(s.points, m.sweep.size());
  EXPECT_EQ(s.skipped_invalid, m.sweep.size() - m.sweep.countValid());
  EXPECT_GT(s.skipped_invalid, 0u);
  EXPECT_EQ(s.integrated, m.sweep.countValid());
  const CrossingStats c = zeroCrossings(layer, truth);
  EXPECT_GT(c.count, 500u);
  EXPECT_LT(c.max_error, 0.25f * layer.voxelSize());

  // Without motion compensation the sensor moved 0.15 m during the sweep and the
  // wall smears: the same data taken as if measured at the stamp.
  TsdfLayer skewed(0.1f, 8);
  TsdfIntegrator skewed_integrator(&skewed, IntegratorConfig());
  const Eigen::Isometry3d at_stamp = pose(m.stamp);
  skewed_integrator.integrateSweep(m.sweep, [&](double) { return at_stamp; });
  EXPECT_GT(zeroCrossings(skewed, truth).max_error, 0.5f * layer.voxelSize());
}

TEST(Deskew, SweepBelowTheHeightThresholdIsSkipped) {
  const MovingSweep m;
  TsdfLayer layer(0.1f, 8);
  IntegratorConfig config;
  config.height_threshold = 3.0f;
  TsdfIntegrator integrator(&layer, config);
  const IntegrationStats s =
      integrator.integrateSweep(m.sweep, trajectoryPoseFunction(m.trajectory, m.base_T_sensor));
  EXPECT_FALSE(integrator.integrationStarted());
  EXPECT_EQ(s.skipped_below_height, m.sweep.size());
  EXPECT_EQ(layer.blockCount(), 0u);
}

namespace {

TsdfLayer colouredSphereLayer() {
  const Sphere sphere{Vector3f(0.3f, 0.1f, 0.2f), 2.0f};
  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, testConfig());
  for (const Scan& s : sphereScans(sphere)) {
    std::vector<float> intensity;
    std::vector<common::Rgb> colors;
    for (const Vector3f& p : s.points) {
      intensity.push_back(p.norm());
      colors.push_back({static_cast<uint8_t>(p.x() * 40), static_cast<uint8_t>(p.y() * 40 + 128),
                        static_cast<uint8_t>(p.z() * 40 + 128)});
    }
    integrator.integrate(s.world_T_sensor, s.points, &intensity, &colors);
  }
  return layer;
}

}  // namespace

TEST(TsdfIo, SaveAndLoadRoundTripExactly) {
  test::TempDir dir;
  TsdfLayer layer = colouredSphereLayer();
  layer.clearUpdated();
  saveLayer(dir.file("map.tsdf"), layer);
  EXPECT_EQ(dir.list().size(), 1u);  // no temporary left behind
  const TsdfLayer loaded = loadLayer(dir.file("map.tsdf"));
  EXPECT_EQ(loaded.voxelSize(), layer.voxelSize());
  EXPECT_EQ(loaded.voxelsPerSide(), layer.voxelsPerSide());
  EXPECT_EQ(loaded.updatedBlocks(kMesh).size(), loaded.blockCount());  // all to be meshed
  EXPECT_EQ(loaded.updatedBlocks(kEsdf).size(), loaded.blockCount());
  layer.clearUpdated();
  for (const Index3& b : layer.blockIndices()) layer.block(b)->markUpdated();
  EXPECT_TRUE(sameLayers(layer, loaded));
  // The file is deterministic: saving the loaded layer gives the same bytes.
  saveLayer(dir.file("again.tsdf"), loaded);
  EXPECT_EQ(test::readText(dir.file("map.tsdf")), test::readText(dir.file("again.tsdf")));
  // An empty layer too.
  saveLayer(dir.file("empty.tsdf"), TsdfLayer(0.2f, 4));
  const TsdfLayer empty = loadLayer(dir.file("empty.tsdf"));
  EXPECT_EQ(empty.blockCount(), 0u);
  EXPECT_FLOAT_EQ(empty.voxelSize(), 0.2f);
}

TEST(TsdfIo, DamagedFilesGiveFormatErrors) {
  test::TempDir dir;
  TsdfLayer layer(0.1f, 4);
  TsdfIntegrator integrator(&layer, testConfig());
  integrator.integrate(Eigen::Isometry3f::Identity(), {Vector3f(3.0f, 0.2f, 0.1f)});
  ASSERT_GT(layer.blockCount(), 0u);
  saveLayer(dir.file("map.tsdf"), layer);
  const std::string good = test::readText(dir.file("map.tsdf"));
  ASSERT_EQ(good.size(), 28u + layer.blockCount() * (12u + 64u * 15u));

  auto expectFormatError = [&](const std::string& bytes, const std::string& reason) {
    test::writeText(dir.file("bad.tsdf"), bytes);
    try {
      loadLayer(dir.file("bad.tsdf"));
      ADD_FAILURE() << "no error for: " << reason;
    } catch (const common::FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
  };
  for (const size_t n :
       {size_t(0), size_t(5), size_t(8), size_t(27), size_t(28), size_t(100), good.size() - 1}) {
    expectFormatError(good.substr(0, n), n < 8 ? "wrong magic" : "truncated");
  }
  std::string bad = good;
  bad[0] = 'X';
  expectFormatError(bad, "wrong magic");
  bad = good;
  bad[8] = 2;
  expectFormatError(bad, "unsupported version 2");
  bad = good;
  bad[16] = 1;  // one voxel per side
  expectFormatError(bad, "out of range");
  bad = good;
  bad[24] = '\x7f';  // an absurd block count in a short file
  bad[27] = '\x7f';
  expectFormatError(bad, "truncated");
  expectFormatError(good + "x", "unexpected bytes");
  bad = good;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&bad[28 + 12 + 4], &nan, 4);  // the first voxel's weight
  expectFormatError(bad, "non-finite");
  if (layer.blockCount() >= 2) {
    bad = good;
    const size_t block_bytes = 12 + 64 * 15;
    bad.replace(28 + block_bytes, 12, good.substr(28, 12));
    expectFormatError(bad, "appears twice");
  }
  EXPECT_THROW(loadLayer(dir.file("missing.tsdf")), common::IoError);
}

namespace {

// Whether the segment a-b passes through the voxel cube [lo, lo + size]^3 (slab test).
bool segmentHitsCube(const Vector3f& a, const Vector3f& b, const Vector3f& lo, float size,
                     float eps) {
  float t0 = 0.0f, t1 = 1.0f;
  const Vector3f d = b - a;
  for (int k = 0; k < 3; ++k) {
    const float l = lo[k] - eps, h = lo[k] + size + eps;
    if (d[k] == 0.0f) {
      if (a[k] < l || a[k] > h) return false;
      continue;
    }
    float ta = (l - a[k]) / d[k], tb = (h - a[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

}  // namespace

TEST(TsdfIntegrator, RaysUpdateExactlyTheVoxelsTheyCrossWithinTheBand) {
  std::srand(7);
  const auto uniform = [](float lo, float hi) -> float {
    return lo + (hi - lo) * static_cast<float>(std::rand()) / RAND_MAX;
  };
  for (int trial = 0; trial < 200; ++trial) {
    TsdfLayer layer(0.1f, 8);
    IntegratorConfig config = testConfig(1);
    config.weight_drop_off = false;  // every voxel of the band gets weight
    TsdfIntegrator integrator(&layer, config);
    Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
    pose.translation() = Vector3f(uniform(-2, 2), uniform(-2, 2), uniform(-2, 2));
    const Vector3f p(uniform(-5, 5), uniform(-5, 5), uniform(-5, 5));
    if (p.norm() < 1.0f) continue;
    integrator.integrate(pose, {p});
    const Vector3f o = pose.translation();
    const Vector3f dir = p.normalized();
    const float trunc = integrator.truncationDistance();
    const Vector3f a = o + dir * (p.norm() - trunc), b = o + dir * (p.norm() + trunc);
    // Every updated voxel is crossed by the band segment...
    size_t updated = 0;
    for (const Index3& bi : layer.blockIndices()) {
      for (int i = 0; i < 512; ++i) {
        if (layer.block(bi)->voxels()[i].weight <= 0.0f) continue;
        ++updated;
        const Index3 g = bi * 8 + Index3(i % 8, (i / 8) % 8, i / 64);
        EXPECT_TRUE(segmentHitsCube(a, b, g.cast<float>() * 0.1f, 0.1f, 1e-4f))
            << "trial " << trial << " voxel " << g.transpose();
      }
    }
    // ... and every voxel the segment crosses (away from the voxels' borders)
    // whose centre lies within the band is updated.
    size_t crossed = 0;
    const Index3 lo = layer.globalIndexOf(a.cwiseMin(b)) - Index3::Ones();
    const Index3 hi = layer.globalIndexOf(a.cwiseMax(b)) + Index3::Ones();
    for (int x = lo.x(); x <= hi.x(); ++x) {
      for (int y = lo.y(); y <= hi.y(); ++y) {
        for (int z = lo.z(); z <= hi.z(); ++z) {
          const Index3 g(x, y, z);
          const Vector3f corner = g.cast<float>() * 0.1f;
          if (!segmentHitsCube(a, b, corner + Vector3f::Constant(1e-3f), 0.1f - 2e-3f, 0.0f)) {
            continue;
          }
          // Behind the band's end a voxel centre may project past -truncation.
          const float sdf = p.norm() - (layer.voxelCentre(g) - o).dot(dir);
          if (sdf < -trunc + 1e-4f) continue;
          ++crossed;
          const TsdfVoxel* v = layer.voxel(g);
          EXPECT_TRUE(v != nullptr && v->weight > 0.0f)
              << "trial " << trial << " voxel " << g.transpose();
        }
      }
    }
    EXPECT_GE(updated, crossed);
  }
}

namespace {

// An organized sweep (rows x columns, row-major) from a sensor at `origin` with
// its x axis towards `target`: ray (r, c) at angles (a, b) of a square grid
// within `half_angle` of the axis; NaN where the ray misses.
struct GridSweep {
  Eigen::Isometry3f world_T_sensor;
  common::PointCloud sweep;
};

GridSweep gridSweep(const Vector3f& origin, const Vector3f& target, float half_angle, int n,
                    const HitFunction& hit) {
  const Scan axes = scanTowards(origin, target, 0.0f, 1.0f, hit);  // for the frame only
  GridSweep g;
  g.world_T_sensor = axes.world_T_sensor;
  g.sweep.width = n;
  g.sweep.height = n;
  g.sweep.points.assign(static_cast<size_t>(n) * n,
                        Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const float a = -half_angle + 2.0f * half_angle * c / (n - 1);
      const float b = -half_angle + 2.0f * half_angle * r / (n - 1);
      const Vector3f d_sensor = Vector3f(1.0f, std::tan(a), std::tan(b)).normalized();
      const std::optional<float> t = hit(origin, g.world_T_sensor.linear() * d_sensor);
      if (t) g.sweep.points[static_cast<size_t>(r) * n + c] = d_sensor * *t;
    }
  }
  return g;
}

IntegrationStats integrateGrid(TsdfIntegrator* integrator, const GridSweep& g) {
  const Eigen::Isometry3d pose = g.world_T_sensor.cast<double>();
  return integrator->integrateSweep(g.sweep, [&](double) { return pose; });
}

IntegratorConfig normalConfig() {
  IntegratorConfig config = testConfig();
  config.normal_distance = true;
  return config;
}

}  // namespace

TEST(TsdfIntegratorNormals, ObliqueViewOfAPlaneIsExactUpToItsBorders) {
  // One view at about 55 degrees of incidence: at the border of the footprint a
  // voxel sees rays on one side only, and its projective distance is off.
  const Plane plane{Vector3f(0.1f, 0.05f, 1.0f).normalized(), 0.123f};
  const auto hit = [&](const Vector3f& o, const Vector3f& d) { return plane.hit(o, d); };
  const GridSweep g =
      gridSweep(Vector3f(0.0f, 0.0f, 2.0f), Vector3f(2.8f, 0.3f, 0.0f), 0.25f, 120, hit);
  const SdfFunction truth = [&](const Vector3f& p) { return plane.sdf(p); };

  TsdfLayer exact(0.1f, 8);
  TsdfIntegrator normals(&exact, normalConfig());
  const IntegrationStats s = integrateGrid(&normals, g);
  EXPECT_EQ(s.integrated, g.sweep.countValid());
  const CrossingStats with_normals = zeroCrossings(exact, truth);
  EXPECT_GT(with_normals.count, 300u);
  // Every crossing, the footprint's borders included: a plane is exact.
  EXPECT_LT(with_normals.max_error, 0.01f * exact.voxelSize());

  TsdfLayer projective(0.1f, 8);
  TsdfIntegrator plain(&projective, testConfig());
  integrateGrid(&plain, g);
  const CrossingStats without = zeroCrossings(projective, truth);
  EXPECT_GT(without.max_error, 0.2f * projective.voxelSize());
}

TEST(TsdfIntegratorNormals, WithoutGridNeighboursTheDistanceIsProjective) {
  const Plane plane{Vector3f(0.0f, 0.3f, 1.0f).normalized(), 0.05f};
  const auto hit = [&](const Vector3f& o, const Vector3f& d) { return plane.hit(o, d); };
  const GridSweep g =
      gridSweep(Vector3f(0.0f, 0.0f, 2.0f), Vector3f(1.0f, 0.2f, 0.0f), 0.3f, 60, hit);
  TsdfLayer reference(0.1f, 8);
  TsdfIntegrator plain(&reference, testConfig());
  integrateGrid(&plain, g);

  // The same points unorganized: no grid, no normals.
  GridSweep flat = g;
  flat.sweep.width = static_cast<uint32_t>(flat.sweep.size());
  flat.sweep.height = 1;
  TsdfLayer unorganized(0.1f, 8);
  TsdfIntegrator a(&unorganized, normalConfig());
  integrateGrid(&a, flat);
  EXPECT_TRUE(sameLayers(reference, unorganized));

  // Every other row and column lost: no point has a valid neighbour.
  GridSweep sparse = g;
  for (size_t i = 0; i < sparse.sweep.size(); ++i) {
    const size_t r = i / sparse.sweep.width, c = i % sparse.sweep.width;
    if (r % 2 == 1 || c % 2 == 1) sparse.sweep.points[i] = Vector3f::Zero();
  }
  TsdfLayer sparse_reference(0.1f, 8), sparse_normals(0.1f, 8);
  TsdfIntegrator b(&sparse_reference, testConfig()), c(&sparse_normals, normalConfig());
  integrateGrid(&b, sparse);
  integrateGrid(&c, sparse);
  EXPECT_GT(sparse_reference.blockCount(), 0u);
  EXPECT_TRUE(sameLayers(sparse_reference, sparse_normals));
  // With the neighbours the distances change.
  TsdfLayer dense_normals(0.1f, 8);
  TsdfIntegrator d(&dense_normals, normalConfig());
  integrateGrid(&d, g);
  EXPECT_FALSE(sameLayers(reference, dense_normals));
}

TEST(TsdfIntegrator, BandBehindTheSurfaceEndsAtBehindTruncation) {
  TsdfLayer layer(0.1f, 8);
  IntegratorConfig config = testConfig(1);
  config.behind_truncation_voxels = 2.0f;  // 0.2 m; the drop-off starts at 0.1 m
  config.normal_distance = true;
  TsdfIntegrator integrator(&layer, config);
  // A 3x3 grid on the plane x = 2.0 seen head-on: the centre ray runs through
  // the voxel centres of row (y, z) = (0, 0); the others pass rows 2-3 away.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.05, 0.05, 0.05);
  common::PointCloud grid;
  grid.width = 3;
  grid.height = 3;
  for (int r = -1; r <= 1; ++r) {
    for (int c = -1; c <= 1; ++c) grid.points.emplace_back(1.95f, 0.3f * c, 0.3f * r);
  }
  integrator.integrateSweep(grid, [&](double) { return pose; });
  const double w = 1.0 / (1.95 * 1.95);
  // In front the band is the truncation distance, 3.5 voxels.
  const TsdfVoxel* front = layer.voxel(Index3(16, 0, 0));  // centre x = 1.65
  ASSERT_NE(front, nullptr);
  EXPECT_NEAR(front->distance, 0.35, 1e-6);
  EXPECT_NEAR(front->weight, w, 1e-7);
  // 0.05 m behind: full weight; 0.15 m: half of it; 0.25 m: outside the band.
  const TsdfVoxel* v20 = layer.voxel(Index3(20, 0, 0));
  const TsdfVoxel* v21 = layer.voxel(Index3(21, 0, 0));
  const TsdfVoxel* v22 = layer.voxel(Index3(22, 0, 0));
  ASSERT_TRUE(v20 != nullptr && v21 != nullptr && v22 != nullptr);
  EXPECT_NEAR(v20->distance, -0.05, 1e-5);
  EXPECT_NEAR(v20->weight, w, 1e-7);
  EXPECT_NEAR(v21->distance, -0.15, 1e-5);
  EXPECT_NEAR(v21->weight, 0.5 * w, 1e-6);
  EXPECT_EQ(v22->weight, 0.0f);

  // A projective distance (no grid, no normal) keeps the whole truncation
  // behind the surface: 0.25 m behind, the drop-off from 0.1 m to 0.35 m leaves 0.4.
  TsdfLayer projective(0.1f, 8);
  TsdfIntegrator single(&projective, config);
  single.integrate(pose.cast<float>(), {Vector3f(1.95f, 0.0f, 0.0f)});
  const TsdfVoxel* p22 = projective.voxel(Index3(22, 0, 0));
  ASSERT_NE(p22, nullptr);
  EXPECT_NEAR(p22->distance, -0.25, 1e-5);
  EXPECT_NEAR(p22->weight, 0.4 * w, 1e-6);

  // A return whose normal is rejected for its neighbours off its tangent plane
  // (the centre 9 cm behind them: an edge) also takes the projective distance,
  // but with the short band: 0.06 m behind it full weight, 0.16 m 0.4 of it,
  // 0.26 m outside.
  grid.points[4].x() = 2.04f;
  TsdfLayer edge(0.1f, 8);
  TsdfIntegrator edge_integrator(&edge, config);
  edge_integrator.integrateSweep(grid, [&](double) { return pose; });
  const double we = 1.0 / (2.04 * 2.04);
  const TsdfVoxel* e21 = edge.voxel(Index3(21, 0, 0));
  const TsdfVoxel* e22 = edge.voxel(Index3(22, 0, 0));
  const TsdfVoxel* e23 = edge.voxel(Index3(23, 0, 0));
  ASSERT_TRUE(e21 != nullptr && e22 != nullptr && e23 != nullptr);
  EXPECT_NEAR(e21->distance, -0.06, 1e-5);
  EXPECT_NEAR(e21->weight, we, 1e-7);
  EXPECT_NEAR(e22->distance, -0.16, 1e-5);
  EXPECT_NEAR(e22->weight, 0.4 * we, 1e-6);
  EXPECT_EQ(e23->weight, 0.0f);

  std::vector<IntegratorConfig> bad(7, testConfig());
  bad[0].behind_truncation_voxels = -1.0f;
  bad[1].normal_max_range_jump = 0.0f;
  bad[2].normal_min_cos_incidence = 1.0f;
  bad[3].normal_min_cos_incidence = std::numeric_limits<float>::quiet_NaN();
  bad[4].footprint_max_voxels = -1.0f;
  bad[5].footprint_max_voxels = std::numeric_limits<float>::quiet_NaN();
  bad[6].normal_max_off_plane_voxels = 0.0f;
  for (const IntegratorConfig& c : bad) {
    EXPECT_THROW(TsdfIntegrator(&layer, c), std::invalid_argument);
  }
}

TEST(TsdfIntegratorNormals, FarCornerReturnStandsForItsOwnVoxel) {
  // A 2x2 grid on the plane x = 30 m, 0.4 m (4 voxels) apart: each return has a
  // neighbour on one side only along the row and the column. The open ends of
  // the corner return at (y, z) = (0.07, 0.07) lie half a voxel past it, so its
  // own voxel is observed in front of the plane, and none farther.
  IntegratorConfig config = IntegratorConfig::forLidar();
  config.height_threshold = -std::numeric_limits<float>::infinity();
  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, config);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.05, 0.07, 0.07);
  common::PointCloud grid;
  grid.width = 2;
  grid.height = 2;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) grid.points.emplace_back(29.95f, 0.4f * c, 0.4f * r);
  }
  integrator.integrateSweep(grid, [&](double) { return pose; });
  const TsdfVoxel* own = layer.voxel(Index3(299, 0, 0));  // centre 0.05 m in front
  ASSERT_NE(own, nullptr);
  EXPECT_GT(own->weight, 0.0f);
  EXPECT_NEAR(own->distance, 0.05, 1e-4);
  for (const Index3& past : {Index3(299, -1, 0), Index3(299, 0, -1)}) {
    const TsdfVoxel* v = layer.voxel(past);
    EXPECT_TRUE(v == nullptr || v->weight == 0.0f);
  }
}

TEST(TsdfIntegratorNormals, FarEdgeReturnMarksTheFreeSpacePastItsOpenSide) {
  // Two rows of three returns on the plane x = 30 m, 0.15 m apart along a row
  // and 0.4 m (4 voxels) apart between the rows, as the top of a pipe from afar
  // with nothing above it. The middle return of the upper row, at z = 0.38 m,
  // has neighbours on both sides along its row and one below it: its footprint
  // reaches down to z = 0.18 m, and its open end half a voxel (0.05 m) above
  // it. The rays to the open end mark the voxel above the return, z in
  // [0.4, 0.5], 0.05 m in front of the plane, and nothing behind it.
  IntegratorConfig config = IntegratorConfig::forLidar();
  config.height_threshold = -std::numeric_limits<float>::infinity();
  TsdfLayer layer(0.1f, 8);
  TsdfIntegrator integrator(&layer, config);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.05, 0.05, 0.05);
  common::PointCloud grid;
  grid.width = 3;
  grid.height = 2;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) grid.points.emplace_back(29.95f, 0.15f * c, -0.07f + 0.4f * r);
  }
  integrator.integrateSweep(grid, [&](double) { return pose; });
  const TsdfVoxel* above = layer.voxel(Index3(299, 2, 4));  // centre (29.95, 0.25, 0.45)
  ASSERT_NE(above, nullptr);
  EXPECT_GT(above->weight, 0.0f);
  EXPECT_NEAR(above->distance, 0.05, 1e-4);
  const TsdfVoxel* behind = layer.voxel(Index3(300, 2, 4));
  EXPECT_TRUE(behind == nullptr || behind->weight == 0.0f);
  // Along the rows the step is 1.5 voxels, too near for an open end.
  for (const Index3& past : {Index3(299, -1, 0), Index3(299, 4, 0), Index3(299, -1, 3)}) {
    const TsdfVoxel* v = layer.voxel(past);
    EXPECT_TRUE(v == nullptr || v->weight == 0.0f);
  }
}

TEST(TsdfIntegratorNormals, ThinSlabSeenFromBothSidesKeepsNoSpuriousSurface) {
  // A 4 cm slab, thinner than the 10 cm voxels, seen from both sides. The rays
  // of one side reach behind it into the voxels that the other side sees in
  // front: with the full band behind the surface the two average to a surface
  // far from the slab; a band of one voxel behind it leaves them free.
  const Box slab{Vector3f(-0.02f, -1.5f, -1.5f), Vector3f(0.02f, 1.5f, 1.5f)};
  const auto hit = [&](const Vector3f& o, const Vector3f& d) { return slab.hit(o, d); };
  std::vector<GridSweep> views;
  for (const float side : {-1.0f, 1.0f}) {
    for (const Vector3f& offset :
         {Vector3f(3.0f, 0.3f, 0.2f), Vector3f(2.5f, -0.8f, 0.6f), Vector3f(3.2f, 0.5f, -0.7f)}) {
      const Vector3f origin(side * offset.x(), offset.y(), offset.z());
      views.push_back(gridSweep(origin, Vector3f(0.0f, 0.0f, 0.0f), 0.3f, 100, hit));
    }
  }
  // The largest distance of a mesh vertex from the slab, within its outline.
  const auto farthest = [&](const IntegratorConfig& config) -> float {
    TsdfLayer layer(0.1f, 8);
    TsdfIntegrator integrator(&layer, config);
    for (const GridSweep& g : views) integrateGrid(&integrator, g);
    MesherConfig mc;
    mc.colour_mode = MeshColourMode::kNone;
    MeshIntegrator mesher(&layer, mc);
    mesher.update(false);
    const common::TriangleMesh mesh = mesher.combinedMesh();
    EXPECT_GT(mesh.triangles.size(), 100u);
    float worst = 0.0f;
    for (const Vector3f& p : mesh.vertices.points) {
      if (std::abs(p.y()) < 1.0f && std::abs(p.z()) < 1.0f) {
        worst = std::max(worst, std::abs(slab.sdf(p)));
      }
    }
    return worst;
  };
  IntegratorConfig thin = normalConfig();
  thin.behind_truncation_voxels = 1.0f;
  EXPECT_LT(farthest(thin), 0.06f);
  EXPECT_GT(farthest(normalConfig()), 0.15f);
}

// Integration starts when the sensor climbs above the height threshold or, in a
// run that begins in flight, once it is takeoff_radius away from the first cloud.
TEST(TsdfIntegrator, StartsAboveTheHeightThresholdOrAwayFromTheFirstCloud) {
  const std::vector<Eigen::Vector3f> wall = {Eigen::Vector3f(2, 0, 0), Eigen::Vector3f(2, 0.1f, 0)};
  auto at = [](float x, float y, float z) {
    return Eigen::Isometry3f(Eigen::Translation3f(x, y, z));
  };
  for (const float radius : {3.0f, 0.0f}) {
    tsdf::TsdfLayer layer(0.1f, 8);
    tsdf::IntegratorConfig c;
    c.height_threshold = 1.5f;
    c.takeoff_radius = radius;
    tsdf::TsdfIntegrator integrator(&layer, c);
    EXPECT_EQ(integrator.integrate(at(0, 0, 1), wall).skipped_below_height, 2u);
    // 2.9 m away and still low: not yet.
    EXPECT_EQ(integrator.integrate(at(2.0f, 2.1f, 1), wall).skipped_below_height, 2u);
    EXPECT_FALSE(integrator.integrationStarted());
    // 3.2 m away (the height does not count): started, unless the radius is off.
    const tsdf::IntegrationStats s = integrator.integrate(at(-3.2f, 0, 1), wall);
    EXPECT_EQ(integrator.integrationStarted(), radius > 0) << radius;
    if (radius > 0) {
      EXPECT_GT(s.voxel_updates, 0u);
    }
    // Above the threshold: started either way.
    integrator.integrate(at(0, 0, 1.6f), wall);
    EXPECT_TRUE(integrator.integrationStarted());
    // After reset() the next cloud is the first again.
    integrator.reset();
    integrator.integrate(at(10, 0, 1), wall);
    EXPECT_FALSE(integrator.integrationStarted());
  }
  tsdf::TsdfLayer layer(0.1f, 8);
  tsdf::IntegratorConfig bad;
  bad.takeoff_radius = -1.0f;
  EXPECT_THROW(tsdf::TsdfIntegrator(&layer, bad), std::invalid_argument);
}
