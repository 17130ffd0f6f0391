// The returns of a ping: a simulated wall at 1 m, outliers in single beams,
// every dtype, and the real Oculus pings of the shared recordings.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/sim/basic_worlds.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sim/sonar_ping.h"
#include "hull_modelling/sonar/detector.h"
#include "hull_modelling/sonar/oculus.h"
#include "test_support.h"

using namespace hull_modelling;

namespace {

// A ping of a wall at distance d square to the sonar's zero-elevation plane
// (the sonar looks along +x of the world, its up axis +z).
sim::SonarPing wallPing(double d, uint32_t seed) {
  static const sim::World world = sim::wallWorld(d);
  static const sim::RayCaster caster(world);
  const sim::SonarSimulator sim(caster, sim::SonarConfig());
  return sim.ping(sim::sonarPose({0, 0, 0}, {1, 0, 0}, {0, 0, 1}), seed);
}

}  // namespace

TEST(SonarDetector, AWallAtOneMetreLiesWithinTheZeroElevationBound) {
  const sim::SonarPing s = wallPing(1.0, 11);
  const sonar::PingDetector detector;
  sonar::DetectionStats stats;
  const std::vector<sonar::BeamReturn> returns = detector.detect(sim::toSonarPing(s), &stats);
  EXPECT_EQ(stats.beams, s.beam_count);
  // The zero-elevation bound at the wall's range r: r sin(aperture / 2).
  const double half_aperture = 0.5 * sim::SonarConfig().vertical_aperture;
  size_t near = 0;
  for (const sonar::BeamReturn& r : returns) {
    // Sonar frame: z forward (the world's x), so the wall is the plane z = 1.
    const double error = std::abs(r.point.z() - 1.0);
    EXPECT_LE(error, r.range * std::sin(half_aperture)) << "beam " << r.beam;
    near += error <= 0.05;
    EXPECT_EQ(r.point.x(), 0.0f);
  }
  EXPECT_GE(returns.size(), 0.9 * s.beam_count);
  EXPECT_GE(near, 0.9 * returns.size());
}

TEST(SonarDetector, OutliersInSingleBeamsAreRemovedByTheWindow) {
  sim::SonarPing s = wallPing(1.0, 12);
  s.dtype = sim::SonarDtype::kUint8;
  // A bright spike at 0.5 m in three lone beams.
  const std::vector<size_t> spiked = {40, 128, 200};
  size_t bin = 0;
  while (s.ranges[bin] < 0.5f) ++bin;
  for (size_t b : spiked) {
    for (size_t r = bin; r < bin + 3; ++r) s.data[r * s.beam_count + b] = 255;
  }
  // The median filter would remove a spike one beam wide too: off in both.
  sonar::DetectorConfig with;
  with.speckle_beams = 1;
  sonar::DetectorConfig open = with;
  open.window_beams = 1;
  open.window_min_returns = 1;
  const auto spikes = [&](const std::vector<sonar::BeamReturn>& rs) {
    std::vector<size_t> out;
    for (const sonar::BeamReturn& r : rs) {
      if (r.range < 0.7f) out.push_back(r.beam);
    }
    return out;
  };
  // Without the window the spikes are the beams' closest returns.
  EXPECT_EQ(spikes(sonar::PingDetector(open).detect(sim::toSonarPing(s))), spiked);
  sonar::DetectionStats stats;
  const std::vector<sonar::BeamReturn> kept =
      sonar::PingDetector(with).detect(sim::toSonarPing(s), &stats);
  EXPECT_TRUE(spikes(kept).empty());
  EXPECT_GE(stats.rejected_by_window, spiked.size());
  EXPECT_GE(kept.size(), 0.9 * s.beam_count);
}

TEST(SonarDetector, EveryDtypeGivesTheSameReturns) {
  const sonar::Ping base = sim::toSonarPing(wallPing(1.5, 13));
  const std::vector<float> intensities = sonar::decodeIntensities(base);
  const sonar::PingDetector detector;
  const std::vector<sonar::BeamReturn> expected = detector.detect(base);
  ASSERT_GT(expected.size(), 200u);
  for (uint32_t d = 0; d < 10; ++d) {
    for (bool big : {false, true}) {
      SCOPED_TRACE(std::string(sonar::dtypeName(d)) + (big ? " big endian" : ""));
      sonar::Ping p = base;
      p.dtype = d;
      p.is_bigendian = big;
      p.data = sonar::encodeIntensities(intensities, d, big);
      const std::vector<sonar::BeamReturn> got = detector.detect(p);
      // int8 and int16 cannot hold the 8-bit values exactly (127 and 32767 are
      // not multiples of 255): their returns may move by a bin.
      const bool exact = d != 1 && d != 3;
      size_t same = 0, near = 0;
      size_t i = 0, j = 0;
      while (i < got.size() && j < expected.size()) {
        if (got[i].beam < expected[j].beam) {
          ++i;
        } else if (got[i].beam > expected[j].beam) {
          ++j;
        } else {
          same += got[i].bin == expected[j].bin;
          near += std::abs(int(got[i].bin) - int(expected[j].bin)) <= 1;
          ++i;
          ++j;
        }
      }
      if (exact) {
        EXPECT_EQ(got.size(), expected.size());
        EXPECT_EQ(same, expected.size());
      } else {
        EXPECT_GE(near, 0.98 * expected.size());
      }
    }
  }
}

TEST(SonarDetector, MalformedPingsThrowAndBadConfigsAreRefused) {
  sonar::Ping p = sim::toSonarPing(wallPing(1.0, 14));
  p.data.resize(p.data.size() - 1);
  EXPECT_THROW(sonar::PingDetector().detect(p), common::FormatError);
  std::vector<sonar::DetectorConfig> bad(5);
  bad[0].speckle_beams = 2;
  bad[1].window_beams = 0;
  bad[2].window_min_returns = 20;
  bad[3].min_range = -1.0f;
  bad[4].cfar.training_cells = 3;
  for (const sonar::DetectorConfig& c : bad) {
    EXPECT_THROW(sonar::PingDetector{c}, std::invalid_argument);
  }
}

// The real pings: first-hit ranges per beam as the recording's README gives them.
TEST(SonarOculus, RealPingsGiveOneReturnPerBeamAtTheSurface) {
  const std::string raw = test::dataPath("oculus/three_pings_8bit.raw");
  const std::string csv = test::dataPath("oculus/three_pings_8bit_first_hit.csv");
  HULL_REQUIRE_DATA(raw);
  HULL_REQUIRE_DATA(csv);
  const std::vector<sonar::OculusPing> pings = sonar::readOculusPings(raw);
  ASSERT_EQ(pings.size(), 3u);
  // The README's first-bin-above-100 range of each beam and ping.
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> first_hit(3);
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(row, cell, ',')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 8u) << line;
    for (int k = 0; k < 3; ++k) first_hit[k].push_back(std::stod(cells[3 + 2 * k]));
  }
  const sonar::PingDetector detector;
  for (size_t k = 0; k < pings.size(); ++k) {
    const sonar::OculusPing& o = pings[k];
    EXPECT_EQ(o.ping_id, 415323u + k);
    EXPECT_DOUBLE_EQ(o.range, 2.0);
    EXPECT_NEAR(o.range_resolution, 0.0028421897, 1e-9);
    ASSERT_EQ(o.ping.beam_count, 256u);
    ASSERT_EQ(o.ping.ranges.size(), 703u);
    EXPECT_NEAR(std::asin(-o.ping.beam_directions[0].y()), -30.0 * M_PI / 180.0, 1e-6);
    ASSERT_EQ(first_hit[k].size(), 256u);
    const std::vector<sonar::BeamReturn> returns = detector.detect(o.ping);
    EXPECT_GE(returns.size(), 245u) << "ping " << o.ping_id;
    // Against the first bin above 100 of each beam (a rising edge a few
    // centimetres long: the despeckled image crosses it a little off).
    size_t within_5cm = 0, within_10cm = 0;
    std::vector<float> ranges;
    for (const sonar::BeamReturn& r : returns) {
      const double d = std::abs(r.range - first_hit[k][r.beam]);
      within_5cm += d <= 0.05;
      within_10cm += d <= 0.10;
      ranges.push_back(r.range);
    }
    EXPECT_GE(within_5cm, 0.78 * returns.size()) << "ping " << o.ping_id;
    EXPECT_GE(within_10cm, 0.93 * returns.size()) << "ping " << o.ping_id;
    // The surface's median first hit is 0.753 m (README).
    std::nth_element(ranges.begin(), ranges.begin() + ranges.size() / 2, ranges.end());
    EXPECT_NEAR(ranges[ranges.size() / 2], 0.753, 0.02);
  }
}

TEST(SonarOculus, TruncatedAndForeignFilesAreRefused) {
  const std::string raw = test::dataPath("oculus/one_ping_8bit.raw");
  HULL_REQUIRE_DATA(raw);
  const std::string bytes = test::readText(raw);
  const std::string cut = ::testing::TempDir() + "/oculus_cut.raw";
  test::writeText(cut, bytes.substr(0, bytes.size() - 100));
  try {
    sonar::readOculusPings(cut);
    ADD_FAILURE() << "a truncated message was read";
  } catch (const common::FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("offset 0: truncated message"), std::string::npos)
        << e.what();
  }
  std::string foreign = bytes;
  foreign[0] = 'X';
  test::writeText(cut, foreign);
  EXPECT_THROW(sonar::readOculusPings(cut), common::FormatError);
  EXPECT_THROW(sonar::readOculusPings(cut + ".missing"), common::IoError);
}

TEST(SonarDetector, DespeckleIsTheMedianOfTheWindowClippedAtTheBorder) {
  // Against a brute-force median, for the 3 x 3 window and a wider one.
  std::vector<float> image(7 * 6);
  uint32_t state = 12345;
  for (float& v : image) {
    state = state * 1664525u + 1013904223u;
    v = static_cast<float>(state >> 24);
  }
  for (int wr : {3, 5}) {
    sonar::DetectorConfig c;
    c.speckle_range_bins = wr;
    c.speckle_beams = 3;
    const std::vector<float> got = sonar::PingDetector(c).despeckle(image, 7, 6);
    for (int r = 0; r < 7; ++r) {
      for (int b = 0; b < 6; ++b) {
        std::vector<float> w;
        for (int rr = std::max(0, r - wr / 2); rr <= std::min(6, r + wr / 2); ++rr) {
          for (int bb = std::max(0, b - 1); bb <= std::min(5, b + 1); ++bb) {
            w.push_back(image[rr * 6 + bb]);
          }
        }
        std::sort(w.begin(), w.end());
        EXPECT_EQ(got[r * 6 + b], w[w.size() / 2]) << wr << " window, bin " << r << " beam " << b;
      }
    }
  }
}

TEST(SonarDetector, StoppingAtEachBeamsReturnFindsWhatAFullScanFinds) {
  // detect() decodes and despeckles only as far as the beams still searched
  // need; the reference scans the whole despeckled image, beam by beam. Beams
  // with no return at all (blanked: the border beams, single beams and a run)
  // are searched to the last bin.
  sonar::Ping base = sim::toSonarPing(wallPing(1.5, 15));
  std::vector<float> intensities = sonar::decodeIntensities(base);
  const size_t nb = base.beam_count, nr = base.ranges.size();
  for (size_t b : {size_t{0}, size_t{1}, size_t{7}, nb / 2, nb / 2 + 1, nb / 2 + 2, nb - 1}) {
    for (size_t r = 0; r < nr; ++r) intensities[r * nb + b] = 0.5f * (r % 7);
  }
  for (uint32_t dtype : {0u, 8u}) {
    base.dtype = dtype;
    base.data = sonar::encodeIntensities(intensities, dtype, false);
    for (int variant = 0; variant < 3; ++variant) {
      SCOPED_TRACE(std::string(sonar::dtypeName(dtype)) + ", variant " + std::to_string(variant));
      sonar::DetectorConfig c;
      c.window_beams = 1;  // every beam's first detection, unfiltered
      c.window_min_returns = 1;
      if (variant == 1) c.speckle_range_bins = 5;
      if (variant == 2) c.cfar.kind = sonar::CfarKind::kOrderedStatistic;
      const sonar::PingDetector detector(c);
      const std::vector<float> image = detector.despeckle(sonar::decodeIntensities(base), nr, nb);
      const sonar::Cfar cfar(detector.cfarFor(base.ranges));
      const size_t first = static_cast<size_t>(
          std::lower_bound(base.ranges.begin(), base.ranges.end(), c.min_range) -
          base.ranges.begin());
      std::vector<size_t> expected(nb, nr);
      for (size_t b = 0; b < nb; ++b) {
        expected[b] = cfar.firstDetection(image.data() + b, nr, nb, first, c.min_intensity);
      }
      std::vector<size_t> got(nb, nr);
      sonar::DetectorScratch scratch;  // reused, as the mapper does
      for (int pass = 0; pass < 2; ++pass) {
        for (const sonar::BeamReturn& r : detector.detect(base, nullptr, &scratch)) {
          got[r.beam] = r.bin;
          EXPECT_EQ(r.intensity, image[r.bin * nb + r.beam]) << "beam " << r.beam;
        }
      }
      size_t found = 0;
      for (size_t b = 0; b < nb; ++b) {
        EXPECT_EQ(got[b], expected[b]) << "beam " << b;
        found += expected[b] < nr;
      }
      EXPECT_GT(found, nb / 2);
      EXPECT_EQ(expected[0], nr);
      EXPECT_EQ(expected[nb / 2 + 1], nr);
    }
  }
}
