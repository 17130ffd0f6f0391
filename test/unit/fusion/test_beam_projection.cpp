#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/fusion/beam_projection.h"
#include "hull_modelling/sim/survey.h"

namespace hm = hull_modelling;
using hm::fusion::AcousticReturn;
using hm::fusion::BeamProjector;
using hm::fusion::Feature;

namespace {

hm::frames::CameraModel camera() {
  hm::frames::CameraModel c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 500.0;
  c.cx = 320.0;
  c.cy = 240.0;
  return c;
}

// The simulated AUV's mounts: the camera 0.15 m above the sonar, both looking
// ahead (sonar x up, y right, z forward; optical x right, y down, z forward).
Eigen::Isometry3d cameraTSonar() {
  const hm::sim::SurveyConfig c;
  return c.auvTCamera().inverse() * c.auvTSonar();
}

Eigen::Vector3d beam(double azimuth) { return {0.0, -std::sin(azimuth), std::cos(azimuth)}; }

}  // namespace

TEST(BeamProjection, TheMountsAreTheHandComputedOnes) {
  const Eigen::Isometry3d t = cameraTSonar();
  EXPECT_TRUE(t.translation().isApprox(Eigen::Vector3d(0, 0.15, 0), 1e-12));
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_TRUE((t.linear() * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
}

// A return at 2 m on the centre beam: the arc's ends at +-10 degrees of
// elevation are (0, 0.15 -+ 2 sin 10, 2 cos 10) in the camera, so v = 240 + 500
// (0.15 -+ 0.347296) / 1.969616 = 189.915 and 366.242, at u = 320. At 30 degrees
// of azimuth the arc keeps x / z = -tan 30 (u = 31.325), and v = 240 + 500 (0.15
// -+ 0.347296) / (1.969616 cos 30) = 182.167 and 385.772.
TEST(BeamProjection, ReturnsMapToTheHandComputedPixelSegments) {
  const BeamProjector p(camera(), cameraTSonar(), 20.0 * M_PI / 180.0);
  const auto centre = p.project(beam(0.0), 2.0);
  ASSERT_TRUE(centre);
  EXPECT_NEAR(centre->top.x(), 320.0, 1e-9);
  EXPECT_NEAR(centre->bottom.x(), 320.0, 1e-9);
  EXPECT_NEAR(centre->top.y(), 189.915, 1e-3);
  EXPECT_NEAR(centre->bottom.y(), 366.242, 1e-3);
  const auto side = p.project(beam(30.0 * M_PI / 180.0), 2.0);
  ASSERT_TRUE(side);
  EXPECT_NEAR(side->top.x(), 31.325, 1e-3);
  EXPECT_NEAR(side->bottom.x(), 31.325, 1e-3);
  EXPECT_NEAR(side->top.y(), 182.167, 1e-3);
  EXPECT_NEAR(side->bottom.y(), 385.772, 1e-3);
  // The distance to a segment: beside it, and beyond its end.
  EXPECT_NEAR(centre->distance({323.0, 250.0}), 3.0, 1e-9);
  EXPECT_NEAR(centre->distance({320.0, 400.0}), 400.0 - 366.242, 1e-3);
  // Out of the image (80 degrees, u < 0) or along the fan's normal: none.
  EXPECT_FALSE(p.project(beam(80.0 * M_PI / 180.0), 2.0));
  EXPECT_FALSE(p.project(Eigen::Vector3d::UnitX(), 2.0));
  EXPECT_FALSE(p.project(beam(0.0), 0.0));
  EXPECT_THROW(BeamProjector(camera(), cameraTSonar(), 0.0), std::invalid_argument);
}

// A point 2 m ahead of the sonar is (0, 0.15, 2) in the camera; seen at half
// scale, (0, 0.075, 1), the sonar's 2 m give the scale 2 through the offset
// (not 2 / |(0, 0.075, 1)| = 1.9972, the ratio without it).
TEST(BeamProjection, TheScaleAccountsForTheOffset) {
  const BeamProjector p(camera(), cameraTSonar(), 20.0 * M_PI / 180.0);
  const auto s = p.scaleOf({0.0, 0.075, 1.0}, 2.0);
  ASSERT_TRUE(s);
  EXPECT_NEAR(*s, 2.0, 1e-12);
  // A feature whose ray passes farther from the sonar than the range: none.
  EXPECT_FALSE(p.scaleOf({1.0, 0.0, 0.001}, 0.1));
  EXPECT_FALSE(p.scaleOf(Eigen::Vector3d::Zero(), 2.0));
}

// Each beam takes the feature nearest the camera within 3 pixels of its
// segment; features elsewhere are left alone.
TEST(BeamProjection, EachReturnMatchesTheNearestFeatureInItsSegment) {
  const BeamProjector p(camera(), cameraTSonar(), 20.0 * M_PI / 180.0);
  const double k = 0.5;  // the visual scale: metric = 2 x visual
  const auto feature = [&](const Eigen::Vector3d& metric) {
    Feature f;
    f.point = k * metric;
    f.pixel = camera().project(metric);
    return f;
  };
  const double a = 30.0 * M_PI / 180.0;
  const Eigen::Vector3d o(0, 0.15, 0);
  const std::vector<AcousticReturn> returns = {{beam(0.0), 2.0}, {beam(a), 2.0}};
  std::vector<Feature> features = {
      feature(o + 3.0 * Eigen::Vector3d(0, 0, 1)),                       // behind the centre return
      feature(o + 2.0 * Eigen::Vector3d(0, 0, 1)),                       // the centre return
      feature(o + 2.0 * Eigen::Vector3d(-std::sin(a), 0, std::cos(a))),  // the side return
      feature(Eigen::Vector3d(1.5, 0.0, 2.0)),                           // in no beam's segment
  };
  // On the side beam's segment too, 0.1 m up its arc but 2.5 m out: farther.
  features.push_back(feature(o + Eigen::Vector3d(-std::sin(a) * 2.5, -0.1, std::cos(a) * 2.5)));
  const std::vector<hm::fusion::Match> m = hm::fusion::matchReturns(p, returns, features);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].beam, 0u);
  EXPECT_EQ(m[0].feature, 1u);
  EXPECT_NEAR(m[0].ratio, 2.0, 1e-9);
  EXPECT_EQ(m[1].beam, 1u);
  EXPECT_EQ(m[1].feature, 2u);
  EXPECT_NEAR(m[1].ratio, 2.0, 1e-9);
}
