// CFAR detection along a beam: the threshold factors against their closed
// forms and against the false-alarm rate they promise on exponential noise.

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/sonar/cfar.h"

using namespace hull_modelling::sonar;

namespace {

CfarConfig config(CfarKind kind, double pfa = 0.1) {
  CfarConfig c;
  c.kind = kind;
  c.false_alarm_rate = pfa;
  return c;
}

const CfarKind kAllKinds[] = {CfarKind::kCellAveraging, CfarKind::kSmallestOf,
                              CfarKind::kGreatestOf, CfarKind::kOrderedStatistic};

}  // namespace

TEST(Cfar, CellAveragingFactorIsTheClosedForm) {
  // alpha = N (Pfa^(-1/N) - 1): 40 (10^(1/40) - 1) = 2.37017.
  EXPECT_NEAR(cfarThresholdFactor(config(CfarKind::kCellAveraging), 40), 2.37017, 1e-4);
  // One cell: Pfa = 1 / (1 + alpha), alpha = 9.
  EXPECT_NEAR(cfarThresholdFactor(config(CfarKind::kCellAveraging), 1), 9.0, 1e-9);
}

TEST(Cfar, SmallestAndGreatestOfWithOneCellPerHalf) {
  // n = 1: Pfa_SO = 2 / (2 + alpha), Pfa_GO = 2 / (1 + alpha) - 2 / (2 + alpha).
  const double so = cfarThresholdFactor(config(CfarKind::kSmallestOf), 2);
  EXPECT_NEAR(2.0 / (2.0 + so), 0.1, 1e-9);
  const double go = cfarThresholdFactor(config(CfarKind::kGreatestOf), 2);
  EXPECT_NEAR(2.0 / (1.0 + go) - 2.0 / (2.0 + go), 0.1, 1e-9);
  // The smaller noise estimate needs the larger factor.
  EXPECT_GT(cfarThresholdFactor(config(CfarKind::kSmallestOf), 40),
            cfarThresholdFactor(config(CfarKind::kCellAveraging), 40));
  EXPECT_LT(cfarThresholdFactor(config(CfarKind::kGreatestOf), 40),
            cfarThresholdFactor(config(CfarKind::kCellAveraging), 40));
}

TEST(Cfar, OrderedStatisticOfOneCellIsCellAveraging) {
  CfarConfig c = config(CfarKind::kOrderedStatistic);
  EXPECT_NEAR(cfarThresholdFactor(c, 1), 9.0, 1e-6);
  // k = N (the largest of N): Pfa = prod (N - i) / (N - i + alpha) over i < N.
  c.os_rank = 1.0;
  const double a = cfarThresholdFactor(c, 4);
  EXPECT_NEAR(4.0 / (4 + a) * 3.0 / (3 + a) * 2.0 / (2 + a) * 1.0 / (1 + a), 0.1, 1e-9);
}

TEST(Cfar, EveryKindKeepsItsFalseAlarmRateOnExponentialNoise) {
  std::mt19937 rng(7);
  std::exponential_distribution<float> noise(0.1f);  // mean 10
  std::vector<float> x(200000);
  for (float& v : x) v = noise(rng);
  for (double pfa : {0.1, 0.01}) {
    for (CfarKind kind : kAllKinds) {
      const Cfar cfar(config(kind, pfa));
      std::vector<uint8_t> hits;
      cfar.detect(x.data(), x.size(), 1, &hits);
      // Only where both halves are complete.
      size_t n = 0, count = 0;
      for (size_t i = 25; i + 25 < x.size(); ++i, ++n) count += hits[i];
      const double rate = double(count) / n;
      SCOPED_TRACE(cfarKindName(kind));
      EXPECT_NEAR(rate, pfa, 0.08 * pfa + 0.001) << "Pfa " << pfa;
    }
  }
}

// A sonar that sends amplitudes through a display gamma (sample = power^(g/2),
// on the 8-bit scale) compresses the noise's spread: tested as they are, the
// samples give almost no false alarms at a promised 0.1, and hide weak echoes;
// raised to 2 / g they give the rate promised.
TEST(Cfar, DisplayGammaSamplesKeepTheRateWhenRaisedToTheirPower) {
  std::mt19937 rng(11);
  std::exponential_distribution<double> power(1e4);  // mean 1e-4 of full scale
  const double gamma = 0.6;
  std::vector<float> x(200000);
  for (float& v : x) v = static_cast<float>(255.0 * std::pow(power(rng), gamma / 2));
  const auto rate = [&](const CfarConfig& c) {
    std::vector<uint8_t> hits;
    Cfar(c).detect(x.data(), x.size(), 1, &hits);
    size_t n = 0, count = 0;
    for (size_t i = 25; i + 25 < x.size(); ++i, ++n) count += hits[i];
    return double(count) / n;
  };
  for (CfarKind kind : kAllKinds) {
    SCOPED_TRACE(cfarKindName(kind));
    CfarConfig c = config(kind, 0.1);
    EXPECT_LT(rate(c), 0.02);
    c.power = 2.0 / gamma;
    EXPECT_NEAR(rate(c), 0.1, 0.012);
  }
  // The threshold comes back in the samples' units: for cell averaging over a
  // constant 4, alpha 4^p in power, so 4 alpha^(1/p) as a sample.
  CfarConfig c = config(CfarKind::kCellAveraging, 0.1);
  c.power = 2.5;
  const std::vector<float> flat(100, 4.0f);
  const double alpha = cfarThresholdFactor(c, c.training_cells);
  EXPECT_NEAR(Cfar(c).threshold(flat.data(), flat.size(), 1, 50), 4.0 * std::pow(alpha, 1 / 2.5),
              1e-3);
}

TEST(Cfar, FindsAShortTargetAboveTheNoiseAndNothingBeforeIt) {
  std::mt19937 rng(3);
  std::exponential_distribution<float> noise(0.1f);  // mean 10
  std::vector<float> x(600);
  for (float& v : x) v = noise(rng);
  for (size_t i = 300; i < 303; ++i) x[i] += 200.0f;  // within the guard cells
  for (CfarKind kind : kAllKinds) {
    SCOPED_TRACE(cfarKindName(kind));
    const Cfar cfar(config(kind, 1e-3));
    std::vector<uint8_t> hits;
    cfar.detect(x.data(), x.size(), 1, &hits);
    EXPECT_TRUE(hits[300]);
    size_t before = 0;
    for (size_t i = 0; i < 295; ++i) before += hits[i];
    EXPECT_LE(before, 3u);
  }
}

TEST(Cfar, SmallestOfFindsTheLeadingEdgeOfAnExtendedEchoThatGreatestOfMasks) {
  // A hull return fills many bins: the lagging half sees the echo, the leading
  // half the dark water in front of it.
  std::mt19937 rng(5);
  std::exponential_distribution<float> noise(0.1f);
  std::vector<float> x(600);
  for (size_t i = 0; i < x.size(); ++i) x[i] = noise(rng) + (i >= 300 ? 200.0f : 0.0f);
  std::vector<uint8_t> hits;
  const auto first = [&](CfarKind kind) {
    Cfar(config(kind, 0.1)).detect(x.data(), x.size(), 1, &hits);
    for (size_t i = 250; i < x.size(); ++i) {
      if (hits[i] && x[i] > 65.0f) return i;
    }
    return x.size();
  };
  const size_t so = first(CfarKind::kSmallestOf);
  EXPECT_GE(so, 300u);
  EXPECT_LE(so, 303u);
  EXPECT_GT(first(CfarKind::kGreatestOf), so);
}

TEST(Cfar, StridedSeriesAndEdgesAndTheFirstSample) {
  // A beam of an image with 3 beams: every third sample.
  std::vector<float> image(3 * 100, 10.0f);
  image[3 * 2 + 1] = 1000.0f;   // bin 2 of beam 1, near the start
  image[3 * 97 + 1] = 1000.0f;  // bin 97, near the end
  const Cfar cfar(config(CfarKind::kSmallestOf));
  std::vector<uint8_t> hits;
  cfar.detect(image.data() + 1, 100, 3, &hits);
  EXPECT_TRUE(hits[2]);
  EXPECT_TRUE(hits[97]);
  EXPECT_FALSE(hits[50]);
  EXPECT_TRUE(std::isfinite(cfar.threshold(image.data() + 1, 100, 3, 0)));
  cfar.detect(image.data() + 1, 100, 3, &hits, 10);  // from bin 10 on
  EXPECT_FALSE(hits[2]);
  EXPECT_TRUE(hits[97]);
  // A single sample has no training cell: never a detection.
  const float one = 5.0f;
  EXPECT_TRUE(std::isinf(cfar.threshold(&one, 1, 1, 0)));
}

TEST(Cfar, BadConfigsAndNamesAreRefused) {
  std::vector<CfarConfig> bad(8);
  bad[0].training_cells = 41;
  bad[1].training_cells = 0;
  bad[2].guard_cells = 3;
  bad[3].false_alarm_rate = 0.0;
  bad[4].false_alarm_rate = std::nan("");
  bad[5].os_rank = 0.0;
  bad[6].power = 0.0;
  bad[7].power = std::nan("");
  for (const CfarConfig& c : bad) EXPECT_THROW(Cfar{c}, std::invalid_argument);
  for (CfarKind kind : kAllKinds) EXPECT_EQ(parseCfarKind(cfarKindName(kind)), kind);
  EXPECT_THROW(parseCfarKind("soca"), std::invalid_argument);
}

TEST(Cfar, FirstDetectionIsTheFirstHitAboveTheGate) {
  std::mt19937 rng(9);
  std::exponential_distribution<float> noise(0.1f);
  std::vector<float> x(3 * 400);
  for (float& v : x) v = noise(rng);
  for (CfarKind kind : kAllKinds) {
    const Cfar cfar(config(kind, 0.05));
    for (size_t beam = 0; beam < 3; ++beam) {
      std::vector<uint8_t> hits;
      cfar.detect(x.data() + beam, 400, 3, &hits, 20);
      size_t expected = 400;
      for (size_t i = 20; i < 400; ++i) {
        if (hits[i] && x[beam + 3 * i] >= 25.0f) {
          expected = i;
          break;
        }
      }
      EXPECT_EQ(cfar.firstDetection(x.data() + beam, 400, 3, 20, 25.0f), expected)
          << cfarKindName(kind) << " beam " << beam;
    }
  }
  const Cfar cfar(config(CfarKind::kSmallestOf));
  EXPECT_EQ(cfar.firstDetection(x.data(), 400, 3, 0, 1e9f), 400u);
}
