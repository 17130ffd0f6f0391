// A wall seen by the simulated OS1-64 from 10, 20 and 40 m, frontally and at
// grazing incidence, mapped as the pipelines map with given poses: the mesh must
// lie wherever the LiDAR saw the wall, and on it.

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/mesh/completeness.h"
#include "hull_modelling/sim/lidar.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/icp.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"

using namespace hull_modelling;

namespace {

// A 16 m x 10 m wall centred at (distance, 0, 0), turned about z by `incidence`
// (rad) from facing the origin, meshed every metre.
sim::World wallWorld(double distance, double incidence) {
  sim::World w;
  w.name = "wall";
  const Eigen::Vector3d centre(distance, 0.0, 0.0);
  const Eigen::Vector3d along(std::sin(incidence), std::cos(incidence), 0.0);
  auto& v = w.structure.mesh.vertices;
  const int nx = 16, nz = 10;
  for (int j = 0; j <= nz; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const Eigen::Vector3d p =
          centre + (i - 0.5 * nx) * along + Eigen::Vector3d(0, 0, j - 0.5 * nz);
      v.push_back(p.cast<float>());
    }
  }
  for (int j = 0; j < nz; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i;
      w.structure.mesh.triangles.emplace_back(a, a + 1, a + nx + 2);
      w.structure.mesh.triangles.emplace_back(a, a + nx + 2, a + nx + 1);
    }
  }
  w.structure.materials.assign(w.structure.mesh.triangles.size(), sim::Material::kHull);
  return w;
}

struct WallResult {
  double completeness = 0.0;  ///< seen samples within a voxel of the mesh
  size_t seen = 0;
  double mean_error = 0.0;  ///< of the mesh vertices within 0.5 m of the wall, m
  size_t vertices = 0;
  /// Mean TSDF distance (along its gradient) at the seen points of the true wall,
  /// m: positive where the map's surface lies behind the wall.
  double mean_signed = 0.0;
};

// One second of flight (10 sweeps) along the wall's face, 1 m sideways and
// 0.5 m up, mapped at 0.10 m as offline_model --poses maps.
WallResult mapWall(double distance, double incidence, bool footprint, bool drop_off = false) {
  const sim::World world = wallWorld(distance, incidence);
  sim::RayCaster caster(world);
  caster.setState(Eigen::Isometry3d::Identity(), -1e3);
  const sim::LidarSimulator lidar(caster, sim::LidarConfig());
  const tsdf::SensorPoseFunction pose = [](double t) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translation() = Eigen::Vector3d(0.0, t, 0.5 * t);
    return p;
  };
  tsdf::IntegratorConfig config = tsdf::IntegratorConfig::forLidar();
  config.height_threshold = -std::numeric_limits<float>::infinity();
  config.normal_footprint = footprint;
  config.weight_drop_off = drop_off;
  tsdf::TsdfLayer layer(0.10f, 16);
  tsdf::TsdfIntegrator integrator(&layer, config);
  mesh::SeenSurface seen(world.structure.mesh, 0.05f, 0.05f);
  for (int k = 0; k < 10; ++k) {
    const common::PointCloud sweep = lidar.sweep(0.1 * k, pose, 1 + k);
    integrator.integrateSweep(sweep, pose);
    for (const tsdf::WorldReturn& r :
         tsdf::sweepInWorld(sweep, pose, config.robot_radius, config.max_range)) {
      seen.add(r.point, r.range);
    }
  }
  tsdf::MeshIntegrator mesher(&layer, tsdf::MesherConfig::forLidar());
  mesher.update(false);
  const common::TriangleMesh mesh = mesher.combinedMesh();

  WallResult out;
  const std::vector<mesh::SurfaceSample> samples = seen.seenSamples();
  const mesh::RangeBand all = mesh::completenessByRange(samples, mesh, 0.10f, {}).back();
  out.completeness = all.fraction();
  out.seen = all.seen;
  const mesh::ClosestPointQuery truth(world.structure.mesh);
  for (const Eigen::Vector3f& p : mesh.vertices.points) {
    const mesh::ClosestPoint c = truth.closest(p.cast<double>(), 0.5);
    if (!c.found()) continue;
    out.mean_error += c.distance;
    ++out.vertices;
  }
  if (out.vertices > 0) out.mean_error /= static_cast<double>(out.vertices);
  size_t sampled = 0;
  for (const mesh::SurfaceSample& x : samples) {
    if (!std::isfinite(x.range)) continue;
    const std::optional<tsdf::DistanceSample> d = tsdf::sampleDistance(layer, x.point, 1e-4f);
    if (!d || !(d->gradient.norm() > 0.5f)) continue;
    out.mean_signed += d->distance / d->gradient.norm();
    ++sampled;
  }
  if (sampled > 0) out.mean_signed /= static_cast<double>(sampled);
  std::printf(
      "wall at %.0f m, incidence %.0f deg, footprint %d: %zu seen samples, %.4f "
      "within a voxel of the mesh; %zu vertices, mean error %.4f m; surface offset %.5f m\n",
      distance, incidence * 180.0 / M_PI, footprint, out.seen, out.completeness, out.vertices,
      out.mean_error, out.mean_signed);
  return out;
}

}  // namespace

TEST(TsdfRangeCompleteness, AWallIsMeshedWhereverItWasSeenFromAfarAndObliquely) {
  for (double distance : {10.0, 20.0, 40.0}) {
    for (double incidence : {0.0, 70.0 * M_PI / 180.0}) {
      const WallResult r = mapWall(distance, incidence, true);
      SCOPED_TRACE(testing::Message() << distance << " m, incidence " << incidence << " rad");
      ASSERT_GT(r.seen, 1000u);
      // At 40 m and 70 degrees the returns along a row lie 0.7 m apart on the
      // wall, more than a footprint spans (footprint_max_voxels).
      EXPECT_GE(r.completeness, distance < 30.0 ? 0.99 : 0.98);
      EXPECT_GT(r.vertices, 1000u);
      EXPECT_LT(r.mean_error, 0.01);
    }
  }
}

TEST(TsdfRangeCompleteness, WithoutFootprintsFarReturnsLeaveGaps) {
  // At 40 m the rows are 0.5 m apart on the wall: lone rays do not join up.
  const WallResult with = mapWall(40.0, 0.0, true);
  const WallResult without = mapWall(40.0, 0.0, false);
  EXPECT_LT(without.completeness, 0.95);
  EXPECT_GE(with.completeness, 0.99);
  EXPECT_LT(with.mean_error, without.mean_error);
}

TEST(TsdfRangeCompleteness, TheSurfaceLiesOnTheReturnsNotBehindThem) {
  // ICP against the map moves each sweep onto the map's surface; a surface a
  // few millimetres behind the returns would pull every sweep back along its
  // rays, and the map after it (the tilt of a whole survey drifted by 0.2 deg
  // so). Weights that fall off behind the surface while range noise spreads
  // the returns across it make that offset.
  for (double distance : {10.0, 20.0}) {
    for (double incidence : {0.0, 70.0 * M_PI / 180.0}) {
      SCOPED_TRACE(testing::Message() << distance << " m, incidence " << incidence << " rad");
      EXPECT_LT(std::abs(mapWall(distance, incidence, true).mean_signed), 0.0003);
    }
  }
  // With the weights falling off behind the surface: 0.8 mm behind at 10 m.
  EXPECT_GT(mapWall(10.0, 0.0, true, true).mean_signed, 0.0006);
}
