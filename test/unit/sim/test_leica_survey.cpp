#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/leica/conversion.h"
#include "hull_modelling/leica/export.h"
#include "hull_modelling/sim/leica_survey.h"
#include "hull_modelling/sim/ray_caster.h"
#include "test_support.h"

using namespace hull_modelling;

TEST(LeicaSurvey, HullScansLieOnTheStructureAndTheMarkerCornersAreSurveyed) {
  const sim::World world = sim::makeHullWorld();
  sim::RayCaster caster(world);
  sim::LeicaSurveyConfig config;
  config.angular_step = 0.01;  // coarse, for speed
  const leica::Export survey = sim::simulateLeicaSurvey(caster, config, 1);
  ASSERT_EQ(survey.setups.size(), 2u);
  EXPECT_GT(survey.scanPointCount(), 2000u);
  // Every scan point, back in `earth`, lies on the world within the range noise:
  // re-casting towards it from the station finds a surface at that distance.
  for (const leica::InstrumentSetup& setup : survey.setups) {
    const Eigen::Vector3d origin = setup.origin() - config.grid_origin;
    const leica::ScanPoints& p = setup.scans.at(0).points;
    for (size_t i = 0; i < p.size(); i += 97) {
      const Eigen::Vector3d d = p.xyz[i].cast<double>();
      const sim::RayHit hit =
          caster.cast(origin, d.normalized(), 1.0, 400.0, sim::WaterMode::kStop);
      ASSERT_TRUE(hit.hit);
      EXPECT_NEAR(hit.distance, d.norm(), 0.01);
    }
  }
  // The first scan has colour, the second not.
  EXPECT_TRUE(survey.setups[0].scans[0].points.hasColour());
  EXPECT_FALSE(survey.setups[1].scans[0].points.hasColour());
  // Marker corners in grid coordinates, 0.4 m apart along the tag's edges.
  const leica::SurveyedPoint* c0 = survey.findPoint("marker_c0");
  const leica::SurveyedPoint* c1 = survey.findPoint("marker_c1");
  ASSERT_NE(c0, nullptr);
  ASSERT_NE(c1, nullptr);
  EXPECT_NEAR((c1->position - c0->position).norm(), world.marker.size, 0.005);
  const Eigen::Vector3d centre = world.earth_T_hull.translation() + config.grid_origin;
  EXPECT_NEAR((c0->position - centre).norm(), world.marker.size / std::sqrt(2.0), 0.005);
}

TEST(LeicaSurvey, ExportRoundTripsThroughTheLeicaReader) {
  test::TempDir dir;
  const sim::World world = sim::makeTankWorld();
  sim::RayCaster caster(world);
  sim::LeicaSurveyConfig config;
  config.angular_step = 0.02;
  const leica::Export survey = sim::simulateLeicaSurvey(caster, config, 2);
  ASSERT_EQ(survey.setups.size(), 3u);
  leica::writeExport(dir.file("survey.xml"), survey);
  const leica::Export back = leica::readExport(dir.file("survey.xml"));
  ASSERT_EQ(back.setups.size(), 3u);
  EXPECT_EQ(back.scanPointCount(), survey.scanPointCount());
  for (size_t k = 0; k < 3; ++k) {
    const leica::ScanPoints& a = survey.setups[k].scans[0].points;
    const leica::ScanPoints& b = back.setups[k].scans[0].points;
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.xyz, b.xyz);
    EXPECT_EQ(a.intensity, b.intensity);
    EXPECT_EQ(a.h_index, b.h_index);
    EXPECT_EQ(a.v_index, b.v_index);
    EXPECT_EQ(a.colors, b.colors);
    EXPECT_NEAR((back.setups[k].station - survey.setups[k].station).norm(), 0.0, 1e-6);
  }
  EXPECT_NE(back.findPoint("marker_c3"), nullptr);
}
