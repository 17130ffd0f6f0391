#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling::sim;

TEST(HullWorld, DimensionsAndMarker) {
  HullWorldConfig config;
  const World w = makeHullWorld(config);
  EXPECT_EQ(w.name, "hull");
  EXPECT_TRUE(w.has_water);
  EXPECT_NO_THROW(w.structure.mesh.validate());
  EXPECT_EQ(w.structure.materials.size(), w.structure.triangleCount());
  // The structure box spans the hull plus propeller and rudder behind the stern.
  const Eigen::Vector3d size = w.structure_box.sizes();
  EXPECT_GT(size.x(), config.length);
  EXPECT_LT(size.x(), config.length + 5.0);
  EXPECT_NEAR(size.y(), config.beam * 1.05, 0.2);
  // Keel to funnel top: draught + freeboard + deck house 8 m + funnel 5 m.
  EXPECT_NEAR(size.z(), config.draught + config.freeboard + 13.0, 0.1);
  // The marker is the origin of `hull`: 1.5 m above the waterline on starboard.
  const Eigen::Vector3d m = w.earth_T_hull.translation();
  EXPECT_NEAR(m.z(), config.marker_height, 0.01);
  // The plate stands upright, 2 cm clear of the flared and curved shell behind
  // it (at its top edge, on the side nearer midships).
  const double half = 0.5 * config.marker_size * 10.0 / 8.0;
  EXPECT_NEAR(m.x(), config.marker_x, 1e-9);
  EXPECT_NEAR(m.y(),
              -hullHalfBreadth(config, config.marker_x - half, config.marker_height + half) - 0.02,
              1e-3);
  // Tag z points into the hull (+y in ship axes), tag x along the ship, y down.
  const Eigen::Matrix3d r = w.marker.hull_T_tag.linear();
  EXPECT_GT(r.col(2).y(), 1.0 - 1e-12);
  EXPECT_GT(r.col(0).x(), 1.0 - 1e-12);
  EXPECT_GT(r.col(0).x(), 0.99);
  EXPECT_LT(r.col(1).z(), -0.99);
}

TEST(RayCaster, HitsTheHullSideAtTheAnalyticRange) {
  const World w = makeHullWorld();
  RayCaster caster(w);
  // From 10 m off the marker, straight at it (in `earth`): the marker plate.
  const Eigen::Vector3d marker = w.earth_T_hull.translation();
  const RayHit h =
      caster.cast(marker + Eigen::Vector3d(0, -10, 0), Eigen::Vector3d(0, 1, 0), 0.0, 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.material, Material::kMarker);
  EXPECT_NEAR(h.distance, 10.0, 1e-4);
  EXPECT_TRUE(h.on_structure);
  EXPECT_NEAR(h.local_point.norm(), 0.0, 1e-4);
  EXPECT_LT(h.normal.y(), -0.99);
  // Beside the plate: the shell, where the hull's half-breadth puts it.
  const RayHit s =
      caster.cast(marker + Eigen::Vector3d(0.6, -10, 0), Eigen::Vector3d(0, 1, 0), 0.0, 100.0);
  ASSERT_TRUE(s.hit);
  EXPECT_EQ(s.material, Material::kHull);
  const HullWorldConfig config;
  EXPECT_NEAR(marker.y() - 10.0 + s.distance,
              -hullHalfBreadth(config, marker.x() + 0.6, marker.z()), 0.005);
}

TEST(RayCaster, FollowsTheStructurePoseAndStopsAtWater) {
  const World w = makeHullWorld();
  RayCaster caster(w);
  const Eigen::Vector3d marker = w.earth_T_hull.translation();
  // Raise the ship by 0.3 m: the ray 0.6 m above the marker now hits the plate's top half.
  Eigen::Isometry3d raised = w.earth_T_hull;
  raised.translation().z() += 0.3;
  caster.setState(raised, 0.3);
  const RayHit h =
      caster.cast(marker + Eigen::Vector3d(0, -10, 0.2), Eigen::Vector3d(0, 1, 0), 0.0, 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.material, Material::kMarker);
  EXPECT_NEAR(h.local_point.z(), -0.1, 1e-4);
  // Straight down from 5 m above the water beside the ship: water at 0.3 m.
  const Eigen::Vector3d above(0, -20, 5.0);
  const RayHit water = caster.cast(above, Eigen::Vector3d(0, 0, -1), 0.0, 100.0, WaterMode::kStop);
  ASSERT_TRUE(water.hit);
  EXPECT_EQ(water.material, Material::kWater);
  EXPECT_NEAR(water.distance, 4.7, 1e-9);
  // Ignoring the water, the ray reaches the seabed 12 m below still water.
  const RayHit bed = caster.cast(above, Eigen::Vector3d(0, 0, -1), 0.0, 100.0);
  ASSERT_TRUE(bed.hit);
  EXPECT_EQ(bed.material, Material::kGround);
  EXPECT_NEAR(bed.distance, 17.01, 1e-3);
  EXPECT_FALSE(caster.cast(above, Eigen::Vector3d(0, 0, 1), 0.0, 100.0).hit);
}

TEST(TankWorld, WallAtTheRadius) {
  TankWorldConfig config;
  const World w = makeTankWorld(config);
  EXPECT_FALSE(w.has_water);
  RayCaster caster(w);
  // Tank centre in `earth` is the origin; a horizontal ray from 30 m out at 10 m
  // height hits the wall (a 180-gon inscribed in the circle) at 15 m radius.
  const RayHit h = caster.cast(Eigen::Vector3d(30, 0.3, 10), Eigen::Vector3d(-1, 0, 0), 0.0, 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.material, Material::kHull);
  const double chord_sag = config.radius * (1 - std::cos(M_PI / config.segments));
  EXPECT_NEAR(h.distance, 30 - std::sqrt(15.0 * 15.0 - 0.09), chord_sag + 1e-3);
  EXPECT_NEAR(w.earth_T_hull.translation().norm(), std::hypot(15.02, 1.5), 1e-9);
}

// The flooded tank: water up to 16 m inside the wall's flats (15 cos(1 deg)),
// which stands still (no tide) as does the tank; the wall seen from inside.
// The wall closes on itself at phi = 0 (earth (15, 0)) without a crack: rays
// in the plane y = 0, where the MAV's LiDAR scans while it faces the tank
// from its start, all meet the wall there, and none reaches the far side.
TEST(TankWorld, TheWallsSeamLetsNoRayThrough) {
  const TankWorldConfig config;
  const World w = makeTankWorld(config);
  RayCaster caster(w);
  const double flats = config.radius * std::cos(M_PI / config.segments);
  int through = 0, rays = 0;
  for (double z = 0.5; z < 19.5; z += 0.001) {
    for (const double slope : {-0.3, 0.0, 0.3}) {
      const Eigen::Vector3d dir = Eigen::Vector3d(-1.0, 0.0, slope).normalized();
      const RayHit h = caster.cast(Eigen::Vector3d(38.0, 0.0, z - 23.0 * slope), dir, 0.0, 100.0);
      ++rays;
      through += !h.hit || h.point.x() < flats - 0.01;
    }
  }
  EXPECT_GT(rays, 50000);
  EXPECT_EQ(through, 0);
}

TEST(TankWorld, FloodedInsideOnly) {
  TankWorldConfig config;
  config.fill_level = 16.0;
  const World w = makeTankWorld(config);
  EXPECT_TRUE(w.has_water);
  EXPECT_EQ(w.water_level, 16.0);
  EXPECT_NEAR(w.water_radius, 15.0 * std::cos(M_PI / 180.0), 1e-12);
  const VesselMotionConfig motion;
  EXPECT_TRUE(earthTHull(w, motion, 900.0).isApprox(w.earth_T_hull, 1e-12));
  EXPECT_EQ(waterLevel(w, motion, 900.0), 16.0);
  RayCaster caster(w);
  // Inside, 10 m up: the surface 6 m above, the wall 15 m away across the water.
  const Eigen::Vector3d inside(0.0, 0.3, 10.0);
  const RayHit up = caster.cast(inside, Eigen::Vector3d::UnitZ(), 0.0, 100.0, WaterMode::kStop);
  ASSERT_TRUE(up.hit);
  EXPECT_EQ(up.material, Material::kWater);
  EXPECT_NEAR(up.distance, 6.0, 1e-9);
  const RayHit wall = caster.cast(inside, Eigen::Vector3d::UnitX(), 0.0, 100.0, WaterMode::kStop);
  ASSERT_TRUE(wall.hit);
  EXPECT_EQ(wall.material, Material::kHull);
  EXPECT_NEAR(wall.distance, std::sqrt(15.0 * 15.0 - 0.09), 15.0 - w.water_radius + 1e-3);
  EXPECT_LT(wall.normal.x(), -0.99);  // the inner face, towards the axis
  // Outside, 18 m up, 10 m from the wall: straight down to the ground, not to
  // the water; and an oblique ray down past the wall to the ground 40 m out.
  const Eigen::Vector3d outside(25.0, 0.0, 18.0);
  const RayHit down = caster.cast(outside, -Eigen::Vector3d::UnitZ(), 0.0, 100.0, WaterMode::kStop);
  ASSERT_TRUE(down.hit);
  EXPECT_EQ(down.material, Material::kGround);
  EXPECT_NEAR(down.distance, 18.0, 1e-3);
  const Eigen::Vector3d oblique = Eigen::Vector3d(1.0, 0.0, -1.2).normalized();
  const RayHit far = caster.cast(outside, oblique, 0.0, 100.0, WaterMode::kStop);
  ASSERT_TRUE(far.hit);
  EXPECT_NE(far.material, Material::kWater);
  // Above the roof the roof comes first.
  const RayHit roof = caster.cast(Eigen::Vector3d(0.2, 0.1, 30.0), -Eigen::Vector3d::UnitZ(), 0.0,
                                  100.0, WaterMode::kStop);
  ASSERT_TRUE(roof.hit);
  EXPECT_EQ(roof.material, Material::kDeck);
  EXPECT_NEAR(roof.distance, 30.0 - 21.5, 0.05);
  // A dry tank is the default; the fill level cannot exceed the wall.
  EXPECT_FALSE(makeTankWorld().has_water);
  config.fill_level = 21.0;
  EXPECT_THROW(makeTankWorld(config), std::invalid_argument);
}

// Wherever the tank's marker is, `hull` is the frame the marker defines: the tag
// has the reference orientation in it (x along the rows, y down, z into the
// wall), and the wall is where the tag faces from.
TEST(TankWorld, HullIsTheFrameOfTheMarker) {
  for (const double azimuth : {-0.35, -M_PI / 2, 2.0}) {
    TankWorldConfig config;
    config.marker_azimuth = azimuth;
    const World w = makeTankWorld(config);
    const Eigen::Matrix3d r = w.marker.hull_T_tag.linear();
    EXPECT_TRUE(r.col(0).isApprox(Eigen::Vector3d::UnitX(), 1e-9)) << azimuth;
    EXPECT_TRUE(r.col(1).isApprox(-Eigen::Vector3d::UnitZ(), 1e-9)) << azimuth;
    EXPECT_TRUE(r.col(2).isApprox(Eigen::Vector3d::UnitY(), 1e-9)) << azimuth;
    EXPECT_TRUE(w.marker.hull_T_tag.translation().isZero(1e-12));
    // In `earth` the tag looks into the wall, towards the tank axis.
    const Eigen::Isometry3d earth_T_tag = w.earth_T_hull * w.marker.hull_T_tag;
    const Eigen::Vector3d into = earth_T_tag.linear().col(2);
    EXPECT_TRUE(into.isApprox(-Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0), 1e-9));
    // The wall 2 cm behind the tag, along its z.
    RayCaster caster(w);
    const RayHit h = caster.cast(earth_T_tag.translation() - 0.5 * into, into, 0.0, 5.0);
    ASSERT_TRUE(h.hit);
    EXPECT_NEAR(h.distance, 0.5, 1e-3);  // the plate itself
  }
}

TEST(SampleSurface, DensityFollowsTheArea) {
  const World w = makeTankWorld();
  const double area = w.structure.area();
  // Wall 2*pi*15*20 = 1885 m^2 plus roof and fittings.
  EXPECT_GT(area, 2 * M_PI * 15 * 20 * 0.99);
  const auto cloud = sampleSurface(w.structure, 0.5, 3);
  EXPECT_NEAR(static_cast<double>(cloud.size()), area / 0.25, 2.0);
  EXPECT_EQ(cloud.normals.size(), cloud.size());
  const auto again = sampleSurface(w.structure, 0.5, 3);
  EXPECT_EQ(again.points[100], cloud.points[100]);
}

TEST(RayCaster, DistanceToTheStructureIsThePointToTriangleDistance) {
  const World w = makeHullWorld();
  RayCaster caster(w);
  // The marker plate is the origin of `hull`; its outward normal is the tag's -z.
  const Eigen::Isometry3d& tag = w.marker.hull_T_tag;
  EXPECT_NEAR(caster.distanceToStructure(tag * Eigen::Vector3d(0, 0, -1.0), 5.0), 1.0, 1e-4);
  EXPECT_NEAR(caster.distanceToStructure(tag * Eigen::Vector3d(0.1, -0.1, -0.3), 5.0), 0.3, 1e-4);
  EXPECT_NEAR(caster.distanceToStructure(Eigen::Vector3d(0, 0, 0), 5.0), 0.0, 1e-4);
  EXPECT_TRUE(std::isinf(caster.distanceToStructure(Eigen::Vector3d(0, -30, 0), 5.0)));
}
