#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/sim/world.h"

#include "hull_modelling/sim/basic_worlds.h"

using namespace hull_modelling::sim;

namespace {

// No random artefacts: only the echoes (and, unless disabled, noise and ringing).
SonarConfig cleanConfig() {
  SonarConfig c;
  c.speckle = 0.0;
  c.spike_probability = 0.0;
  c.multipath_probability = 0.0;
  return c;
}

// First bin whose sample exceeds the threshold, beyond the ringing; -1 when none.
int firstAbove(const SonarPing& p, size_t beam, float threshold, double from) {
  for (size_t r = 0; r < p.rangeCount(); ++r) {
    if (p.ranges[r] >= from && p.sample(r, beam) > threshold) return static_cast<int>(r);
  }
  return -1;
}

double binWidth(const SonarConfig& c) { return (c.range_max - c.range_min) / c.range_bins; }

// The sample of a linear amplitude.
double sampleOf(double amplitude, const SonarConfig& c) { return std::pow(amplitude, c.gamma); }

// Mean sample of Rayleigh noise of RMS amplitude n: n^gamma * Gamma(1 + gamma / 2).
double noiseMean(const SonarConfig& c) {
  return sampleOf(c.noise_floor, c) * std::tgamma(1 + 0.5 * c.gamma);
}

// Mean sample over the bins with centres in [r0, r1] and the given beams.
double meanSample(const SonarPing& p, double r0, double r1, size_t b0, size_t b1) {
  double sum = 0.0;
  int n = 0;
  for (size_t r = 0; r < p.rangeCount(); ++r) {
    if (p.ranges[r] < r0 || p.ranges[r] > r1) continue;
    for (size_t b = b0; b < b1; ++b, ++n) sum += p.sample(r, b);
  }
  return n ? sum / n : 0.0;
}

}  // namespace

TEST(SonarGeometry, BeamsRangesAndDataSize) {
  const World w = emptyWorld(false);
  RayCaster caster(w);
  SonarConfig c;
  const SonarPing p = SonarSimulator(caster, c).ping(Eigen::Isometry3d::Identity(), 1);
  ASSERT_EQ(p.beam_count, 256u);
  ASSERT_EQ(p.azimuths.size(), 256u);
  ASSERT_EQ(p.beam_directions.size(), 256u);
  EXPECT_NEAR(p.azimuths.front(), -0.5 * c.horizontal_fov, 1e-6);
  EXPECT_NEAR(p.azimuths.back(), 0.5 * c.horizontal_fov, 1e-6);
  const double step = std::sin(p.azimuths[1]) - std::sin(p.azimuths[0]);
  for (size_t b = 0; b < p.beam_count; ++b) {
    const float a = p.azimuths[b];
    const Eigen::Vector3f& d = p.beam_directions[b];
    EXPECT_NEAR(d.norm(), 1.0, 1e-6);
    EXPECT_NEAR(d.x(), 0.0, 1e-7);
    EXPECT_NEAR(d.y(), -std::sin(a), 1e-6);
    EXPECT_NEAR(d.z(), std::cos(a), 1e-6);
    EXPECT_NEAR(p.azimuths[b], -p.azimuths[p.beam_count - 1 - b], 1e-6);
    if (b > 0) {
      EXPECT_NEAR(std::sin(p.azimuths[b]) - std::sin(p.azimuths[b - 1]), step, 1e-6);
    }
  }
  // Bin centres tile [range_min, range_max].
  const double bw = binWidth(c);
  ASSERT_EQ(p.rangeCount(), 500u);
  EXPECT_NEAR(p.ranges.front(), c.range_min + 0.5 * bw, 1e-6);
  EXPECT_NEAR(p.ranges.back(), c.range_max - 0.5 * bw, 1e-5);
  for (size_t r = 1; r < p.rangeCount(); ++r) EXPECT_NEAR(p.ranges[r] - p.ranges[r - 1], bw, 1e-5);
  EXPECT_EQ(p.data.size(), 500u * 256u);
  EXPECT_EQ(p.dtype, SonarDtype::kUint8);
  EXPECT_EQ(static_cast<uint32_t>(p.dtype), 0u);  // DTYPE_UINT8
  EXPECT_FALSE(p.is_bigendian);
  EXPECT_FLOAT_EQ(p.frequency, c.frequency);
  EXPECT_FLOAT_EQ(p.sound_speed, c.sound_speed);
  ASSERT_EQ(p.tx_beamwidths.size(), 1u);
  ASSERT_EQ(p.rx_beamwidths.size(), 1u);
  EXPECT_FLOAT_EQ(p.tx_beamwidths[0], c.vertical_aperture);
  EXPECT_FLOAT_EQ(p.rx_beamwidths[0], c.horizontal_beamwidth);

  // Uniform in angle, 60 degrees, float samples.
  c.beam_spacing = BeamSpacing::kUniformAngle;
  c.horizontal_fov = 60.0 * M_PI / 180.0;
  c.beam_count = 128;
  c.range_bins = 700;
  c.dtype = SonarDtype::kFloat32;
  const SonarPing q = SonarSimulator(caster, c).ping(Eigen::Isometry3d::Identity(), 1);
  EXPECT_EQ(q.data.size(), 700u * 128u * 4u);
  EXPECT_EQ(static_cast<uint32_t>(q.dtype), 8u);  // DTYPE_FLOAT32
  for (size_t b = 1; b < q.beam_count; ++b) {
    EXPECT_NEAR(q.azimuths[b] - q.azimuths[b - 1], c.horizontal_fov / 127, 1e-6);
  }
}

TEST(SonarGeometry, BinMajorLayoutOnAKnownPixel) {
  // A thin vertical steel strip 2 m ahead on the central beam of an odd fan: only
  // that beam sees it (beams are 0.47 deg = 1.6 cm apart there).
  World w = emptyWorld(false);
  addQuad(w.structure, {2.f, 0.008f, -1.f}, {2.f, -0.008f, -1.f}, {2.f, -0.008f, 1.f},
          {2.f, 0.008f, 1.f}, Material::kHull);
  RayCaster caster(w);
  SonarConfig c = cleanConfig();
  c.beam_count = 129;
  c.horizontal_fov = 60.0 * M_PI / 180.0;
  c.beam_overlap = 0.0;
  c.sidelobe_level = 0.0;
  c.noise_floor = 0.0;
  c.ringing_level = 0.0;
  const Eigen::Isometry3d pose = sonarPose({0, 0, 0}, {1, 0, 0}, {0, 0, 1});
  const SonarPing p = SonarSimulator(caster, c).ping(pose, 3);
  const size_t nb = p.beam_count, nr = p.rangeCount();
  const size_t r = static_cast<size_t>((2.0 - c.range_min) / binWidth(c));
  EXPECT_GT(p.data[r * nb + 64], 50);
  EXPECT_EQ(p.data[r * nb + 63], 0);
  EXPECT_EQ(p.data[r * nb + 65], 0);
  EXPECT_EQ(p.data[64 * nr + r], 0);  // not beam major
  size_t lit = 0;
  for (size_t i = 0; i < p.data.size(); ++i) {
    if (p.data[i] == 0) continue;
    ++lit;
    EXPECT_EQ(i % nb, 64u);
    EXPECT_LE(std::abs(static_cast<int>(i / nb) - static_cast<int>(r)), 3);
  }
  EXPECT_GE(lit, 1u);
  EXPECT_NEAR(p.true_range[64], 2.0, 1e-4);
  EXPECT_TRUE(std::isnan(p.true_range[63]));

  // The float image has the same layout: the 8-bit one is its clamped rounding.
  c.dtype = SonarDtype::kFloat32;
  const SonarPing f = SonarSimulator(caster, c).ping(pose, 3);
  for (size_t i = 0; i < p.data.size(); ++i) {
    const float v = f.sample(i / nb, i % nb);
    EXPECT_EQ(p.data[i], std::lround(255.f * std::min(v, 1.f)));
  }
}

TEST(SonarWall, LeadingEdgeAtTheTrueRange) {
  const double d = 2.0;
  const World w = wallWorld(d);
  RayCaster caster(w);
  const SonarConfig c = cleanConfig();
  const Eigen::Isometry3d pose = sonarPose({0, 0, 0}, {1, 0, 0}, {0, 0, 1});
  const SonarPing p = SonarSimulator(caster, c).ping(pose, 7);
  const double bw = binWidth(c);
  // Up to 35 deg the 1 deg main lobe meets the wall within d tan(a) / cos(a) * 1 deg
  // < 1.2 bins around the beam axis; further out the lobe's near edge leads.
  int checked = 0;
  for (size_t b = 0; b < p.beam_count; ++b) {
    const double a = p.azimuths[b];
    if (std::abs(a) > 35.0 * M_PI / 180.0) continue;
    const double truth = d / std::cos(a);
    const int first = firstAbove(p, b, 0.5f, 0.5);
    ASSERT_GE(first, 0) << "beam " << b;
    EXPECT_NEAR(p.ranges[first], truth, bw) << "beam " << b << " azimuth " << a;
    ++checked;
    if (std::abs(a) < 10.0 * M_PI / 180.0) {
      size_t peak = 0;
      for (size_t r = 1; r < p.rangeCount(); ++r) {
        if (p.sample(r, b) > p.sample(peak, b)) peak = r;
      }
      EXPECT_NEAR(p.ranges[peak], truth, bw) << "beam " << b;
    }
  }
  EXPECT_GT(checked, 100);
  // Nothing above the noise in front of the wall, beyond the ringing.
  for (size_t b = 100; b < 156; ++b) {
    for (size_t r = 0; p.ranges[r] < d - 3 * bw; ++r) {
      if (p.ranges[r] > 0.4) {
        EXPECT_LT(p.sample(r, b), sampleOf(5 * c.noise_floor, c));
      }
    }
  }
}

TEST(SonarWall, LeadingEdgeWithSpeckle) {
  // Default settings: speckle moves single bins, but the leading edge of most beams
  // still falls within a bin of the true range.
  const double d = 3.0;
  const World w = wallWorld(d);
  RayCaster caster(w);
  SonarConfig c;
  c.spike_probability = 0.0;
  const Eigen::Isometry3d pose = sonarPose({0, 0, 0}, {1, 0, 0}, {0, 0, 1});
  const SonarPing p = SonarSimulator(caster, c).ping(pose, 11);
  int good = 0, n = 0;
  for (size_t b = 0; b < p.beam_count; ++b) {
    const double a = p.azimuths[b];
    if (std::abs(a) > 30.0 * M_PI / 180.0) continue;
    const int first = firstAbove(p, b, 0.5f, 0.5);
    ++n;
    if (first >= 0 && std::abs(p.ranges[first] - d / std::cos(a)) <= binWidth(c)) ++good;
  }
  EXPECT_GT(n, 100);
  EXPECT_GT(good, 0.75 * n);
}

TEST(SonarWall, HullSideSeenFromTheAuv) {
  // 2 m off the starboard side at midships, 1 m below the still water, where the
  // side is 6.944 m from the centre line (half-breadth 7 (1 - (1/5)^3)) and nearly upright.
  const World w = makeHullWorld();
  RayCaster caster(w);
  const SonarConfig c = cleanConfig();
  const Eigen::Vector3d pos(0, -6.944 - 2.0, -1.0);
  const Eigen::Isometry3d pose = sonarPose(pos, {0, 1, 0}, {0, 0, 1});
  const SonarPing p = SonarSimulator(caster, c).ping(pose, 5);
  int checked = 0;
  for (size_t b = 0; b < p.beam_count; ++b) {
    if (std::abs(p.azimuths[b]) > 40.0 * M_PI / 180.0) continue;
    ASSERT_TRUE(std::isfinite(p.true_range[b])) << "beam " << b;
    if (b == 128) {
      EXPECT_NEAR(p.true_range[b], 2.0, 0.02);
    }
    EXPECT_GT(p.true_range[b], 1.9);
    EXPECT_LT(p.true_range[b], 2.0 / std::cos(p.azimuths[b]) + 0.2);
    const int first = firstAbove(p, b, 0.5f, 0.5);
    ASSERT_GE(first, 0) << "beam " << b;
    EXPECT_NEAR(p.ranges[first], p.true_first_range[b], binWidth(c)) << "beam " << b;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// Inside the flooded tank, along the AUV's mission: the base 1 m inside the
// wall's flats facing it, the sonar 0.45 m ahead of the base, so the centre beam
// meets the wall (seen from inside) at 0.55 m plus what the 2 m chords of the
// circle cut off (3.6 cm at most), and every beam within 60 degrees meets the
// wall at the sonar's height; the echoes lead at the true ranges.
TEST(SonarWall, InnerWallOfTheFloodedTankAlongTheMission) {
  SurveyConfig survey;
  survey.world = "tank";
  survey.scenario = "auv";
  const World w = makeWorld(survey);
  ASSERT_TRUE(w.has_water);
  survey.scenario = "mav";
  EXPECT_FALSE(makeWorld(survey).has_water);  // the MAV's tank stays dry
  RayCaster caster(w);
  const SonarConfig c = cleanConfig();
  const SonarSimulator sonar(caster, c);
  const WaypointTrajectory t = auvMission(w, survey.hull, survey.tank, survey.mission, 0.0);
  const double flats = w.water_radius;
  const double expected = survey.mission.auv_standoff - survey.auv_T_sonar.translation().x();
  ASSERT_NEAR(expected, 0.55, 1e-12);
  int pings = 0;
  for (double s = 0.0; s < t.endTime(); s += 37.0, ++pings) {
    const BodyState body = t.state(s);
    EXPECT_EQ(body.tilt, 0.0);  // the wall is vertical
    const Eigen::Isometry3d earth_T_sonar = body.pose * survey.auvTSonar(body.tilt);
    const SonarPing p = sonar.ping(earth_T_sonar, 11 + pings);
    size_t centre = 0;
    for (size_t b = 0; b < p.beam_count; ++b) {
      if (std::abs(p.azimuths[b]) < std::abs(p.azimuths[centre])) centre = b;
    }
    EXPECT_GE(p.true_range[centre], expected - 1e-3) << s;
    EXPECT_LE(p.true_range[centre], expected + 0.04) << s;
    int checked = 0;
    for (size_t b = 0; b < p.beam_count; ++b) {
      if (std::abs(p.azimuths[b]) > 60.0 * M_PI / 180.0) continue;
      ASSERT_TRUE(std::isfinite(p.true_range[b])) << s << " beam " << b;
      const Eigen::Vector3d q = earth_T_sonar * p.true_point[b].cast<double>();
      EXPECT_GE(q.head<2>().norm(), flats - 1e-3) << s << " beam " << b;
      EXPECT_LE(q.head<2>().norm(), 15.0 + 1e-3) << s << " beam " << b;
      EXPECT_NEAR(q.z(), earth_T_sonar.translation().z(), 1e-3);
      if (std::abs(p.azimuths[b]) > 40.0 * M_PI / 180.0) continue;
      const int first = firstAbove(p, b, 0.5f, 0.3);
      ASSERT_GE(first, 0) << s << " beam " << b;
      EXPECT_NEAR(p.ranges[first], p.true_first_range[b], binWidth(c)) << s << " beam " << b;
      ++checked;
    }
    EXPECT_GT(checked, 100) << s;
  }
  EXPECT_GE(pings, 15);
}

TEST(SonarOpenWater, OnlyTheNoiseFloor) {
  const World w = emptyWorld(false);
  RayCaster caster(w);
  SonarConfig c;
  c.spike_probability = 0.0;
  const SonarPing p = SonarSimulator(caster, c).ping(Eigen::Isometry3d::Identity(), 2);
  double sum = 0.0;
  int n = 0;
  float max_value = 0.f;
  for (size_t r = 0; r < p.rangeCount(); ++r) {
    if (p.ranges[r] < c.range_min + 10 * c.ringing_length) continue;
    for (size_t b = 0; b < p.beam_count; ++b, ++n) {
      sum += p.sample(r, b);
      max_value = std::max(max_value, p.sample(r, b));
    }
  }
  // A Rayleigh amplitude exceeds 5 times its RMS with probability e^-25.
  EXPECT_NEAR(sum / n, noiseMean(c), 0.03 * noiseMean(c));
  EXPECT_LT(max_value, sampleOf(5 * c.noise_floor, c));
  // The first bins ring.
  EXPECT_GT(meanSample(p, 0, c.range_min + binWidth(c) * 1.1, 0, p.beam_count), 2 * noiseMean(c));
  for (size_t b = 0; b < p.beam_count; ++b) EXPECT_TRUE(std::isnan(p.true_range[b]));
  for (size_t b = 0; b < p.beam_count; ++b) EXPECT_TRUE(std::isnan(p.true_first_range[b]));
}

TEST(SonarOpenWater, SpikesAreOutliers) {
  const World w = emptyWorld(false);
  RayCaster caster(w);
  SonarConfig c;
  c.spike_probability = 1.0;
  c.ringing_level = 0.0;
  c.speckle = 0.0;
  const SonarPing p = SonarSimulator(caster, c).ping(Eigen::Isometry3d::Identity(), 4);
  for (size_t b = 0; b < p.beam_count; ++b) {
    EXPECT_GE(firstAbove(p, b, 0.3f, 0.0), 0) << "beam " << b;
  }
}

TEST(SonarSurface, SurfaceBandAndItsGhost) {
  // 1 m below the surface, tilted up by 60 deg: the aperture (+-10 deg) meets the
  // surface of the central beams between 1/sin(70) and 1/sin(50) m, its ghost at twice that.
  const World w = emptyWorld(true);
  RayCaster caster(w);
  SonarConfig c;
  c.spike_probability = 0.0;
  c.multipath_probability = 1.0;
  c.sidelobe_level = 0.0;  // off-axis beams meet the surface further away
  const double tilt = 60.0 * M_PI / 180.0;
  const Eigen::Vector3d forward(std::cos(tilt), 0, std::sin(tilt));
  const Eigen::Vector3d up(-std::sin(tilt), 0, std::cos(tilt));
  const Eigen::Isometry3d pose = sonarPose({0, 0, -1}, forward, up);
  const SonarPing p = SonarSimulator(caster, c).ping(pose, 9);
  const double noise_mean = noiseMean(c);
  const double r0 = 1 / std::sin(70 * M_PI / 180), r1 = 1 / std::sin(50 * M_PI / 180);
  // Central beams (|a| < 6 deg): their surface ranges differ by less than 1 %.
  EXPECT_GT(meanSample(p, r0 + 0.03, r1 - 0.03, 118, 138), 4 * noise_mean);
  EXPECT_NEAR(meanSample(p, 1.5, 1.9, 118, 138), noise_mean, 0.05 * noise_mean);
  EXPECT_GT(meanSample(p, 2 * r0 + 0.05, 2 * r1 - 0.05, 118, 138), 2 * noise_mean);
  EXPECT_NEAR(meanSample(p, 3.0, 9.0, 118, 138), noise_mean, 0.05 * noise_mean);
  // The surface is no solid return.
  EXPECT_TRUE(std::isnan(p.true_range[128]));
  // Without multipath, no ghost.
  c.multipath_probability = 0.0;
  const SonarPing q = SonarSimulator(caster, c).ping(pose, 9);
  EXPECT_NEAR(meanSample(q, 2 * r0 + 0.05, 2 * r1 - 0.05, 118, 138), noise_mean, 0.1 * noise_mean);
}

TEST(SonarDeterminism, SameSeedSameBytes) {
  const World w = makeHullWorld();
  RayCaster caster(w);
  const SonarSimulator sim(caster);
  const Eigen::Vector3d pos(5, -9.5, -1.5);
  const Eigen::Isometry3d pose = sonarPose(pos, {0.3, 1, 0}, {0, 0, 1});
  const SonarPing a = sim.ping(pose, 42);
  const SonarPing b = sim.ping(pose, 42);
  const SonarPing other = sim.ping(pose, 43);
  EXPECT_EQ(a.data, b.data);
  EXPECT_NE(a.data, other.data);
  for (size_t i = 0; i < a.beam_count; ++i) {
    EXPECT_TRUE(a.true_range[i] == other.true_range[i] ||
                (std::isnan(a.true_range[i]) && std::isnan(other.true_range[i])));
  }
}

TEST(SonarTruth, ClosestRangePerBeamOnAWall) {
  const double d = 5.0;
  const World w = wallWorld(d);
  RayCaster caster(w);
  const SonarConfig c;
  // Yawed left by 0.2 rad: a beam at azimuth a meets the wall at d / cos(a + 0.2).
  const Eigen::Vector3d forward(std::cos(0.2), std::sin(0.2), 0);
  const Eigen::Isometry3d pose = sonarPose({0, 0, 0}, forward, {0, 0, 1});
  const SonarPing p = SonarSimulator(caster, c).ping(pose, 1);
  const double slice = c.vertical_aperture / c.elevation_rays;
  int seen = 0, beyond = 0;
  for (size_t b = 0; b < p.beam_count; ++b) {
    const double a = p.azimuths[b];
    const double truth = d / std::cos(a + 0.2);  // positive azimuth turns left, like the yaw
    if (truth > c.range_max || truth < 0) {
      EXPECT_TRUE(std::isnan(p.true_range[b])) << "beam " << b;
      ++beyond;
      continue;
    }
    ++seen;
    EXPECT_NEAR(p.true_range[b], truth, 1e-4 * truth) << "beam " << b;
    const Eigen::Vector3f expected = p.beam_directions[b] * static_cast<float>(truth);
    EXPECT_LT((p.true_point[b] - expected).norm(), 1e-3);
    // The leading edge over the elevation rays: the rays nearest zero elevation,
    // within half a slice of it.
    EXPECT_GE(p.true_first_range[b], truth * (1 - 1e-5));
    EXPECT_LE(p.true_first_range[b], truth / std::cos(slice) * (1 + 1e-5));
  }
  EXPECT_GT(seen, 100);
  EXPECT_GT(beyond, 10);
}

TEST(SonarConfig, RejectsBadParameters) {
  const World w = emptyWorld(false);
  RayCaster caster(w);
  SonarConfig c;
  c.range_max = c.range_min;
  EXPECT_THROW(SonarSimulator(caster, c), std::invalid_argument);
  c = SonarConfig();
  c.beam_count = 0;
  EXPECT_THROW(SonarSimulator(caster, c), std::invalid_argument);
  c = SonarConfig();
  c.speckle = 2.0;
  EXPECT_THROW(SonarSimulator(caster, c), std::invalid_argument);
  EXPECT_NO_THROW(SonarSimulator(caster, SonarConfig()));
}
