#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "hull_modelling/fusion/scale_estimator.h"

using hull_modelling::fusion::ScaleEstimate;
using hull_modelling::fusion::ScaleEstimator;
using hull_modelling::fusion::ScaleEstimatorConfig;

TEST(ScaleEstimator, NormalQuantiles) {
  EXPECT_NEAR(ScaleEstimator::normalQuantile(0.95), 1.959964, 1e-6);
  EXPECT_NEAR(ScaleEstimator::normalQuantile(0.6827), 1.0, 1e-3);
  EXPECT_THROW(ScaleEstimator::normalQuantile(1.0), std::invalid_argument);
}

// {1.0, 1.1, 0.9, 1.05, 0.95, 3.0}: from the median 1.025 and the MAD 0.075
// (sigma 0.1112) the interval [0.807, 1.243] drops 3.0; the Gaussian of the
// other five has mean 1.0 and deviation sqrt(0.025 / 5) = 0.070711, whose 95 %
// interval [0.861410, 1.138590] keeps all five.
TEST(ScaleEstimator, HandComputedSample) {
  ScaleEstimator e;
  const ScaleEstimate& s = e.update(10.0, {1.0, 1.1, 0.9, 1.05, 0.95, 3.0});
  ASSERT_TRUE(s.valid);
  EXPECT_FALSE(s.stale);
  EXPECT_NEAR(s.scale, 1.0, 1e-12);
  EXPECT_NEAR(s.stddev, 0.0707107, 1e-6);
  EXPECT_NEAR(s.lower, 0.861410, 1e-6);
  EXPECT_NEAR(s.upper, 1.138590, 1e-6);
  EXPECT_EQ(s.used, 5u);
  EXPECT_EQ(s.rejected, 1u);
}

// Too few matches, or none usable (NaN, negative), keep the estimate, stale.
TEST(ScaleEstimator, TooFewMatchesKeepTheLastEstimateStale) {
  ScaleEstimator e;
  EXPECT_FALSE(e.update(1.0, {}).valid);
  e.update(2.0, {2.0, 2.1, 1.9, 2.05, 1.95});
  ASSERT_TRUE(e.estimate().valid);
  ASSERT_FALSE(e.estimate().stale);
  const ScaleEstimate& s = e.update(2.1, {NAN, -1.0, 0.0, 7.0});
  EXPECT_TRUE(s.valid);
  EXPECT_TRUE(s.stale);
  EXPECT_NEAR(s.scale, 2.0, 1e-12);
  EXPECT_EQ(s.stamp, 2.0);
}

// 10 pings a second of 10 ratios around 2.0 (1 % noise), 20 % of them outliers
// drawn anywhere in [0.5, 5]: within 2 % after 10 s, for several seeds.
TEST(ScaleEstimator, WithinTwoPercentWithTwentyPercentOutliers) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 0.02);
    std::uniform_real_distribution<double> anywhere(0.5, 5.0), u(0.0, 1.0);
    ScaleEstimator e;
    for (int k = 0; k <= 100; ++k) {
      std::vector<double> r;
      for (int i = 0; i < 10; ++i) r.push_back(u(rng) < 0.2 ? anywhere(rng) : 2.0 + noise(rng));
      e.update(0.1 * k, r);
    }
    const ScaleEstimate& s = e.estimate();
    ASSERT_TRUE(s.valid) << seed;
    EXPECT_NEAR(s.scale, 2.0, 0.02 * 2.0) << seed;
    EXPECT_GT(s.rejected, 0u) << seed;
    EXPECT_EQ(s.resets, 0u) << seed;
  }
}

// The visual odometry's scale jumps by 25 % (metric/visual from 2.0 to 1.6):
// three disagreeing pings restart the window from them (0.3 s at 10 Hz), and a
// lone bad ping does not.
TEST(ScaleEstimator, FollowsAJumpButNotALoneBadPing) {
  ScaleEstimator e;
  double t = 0.0;
  auto ping = [&](double value) {
    t += 0.1;
    return e.update(t, {value * 0.99, value, value * 1.01, value * 0.995, value * 1.005});
  };
  for (int k = 0; k < 30; ++k) ping(2.0);
  ping(3.0);  // one bad ping
  EXPECT_NEAR(e.estimate().scale, 2.0, 1e-9);
  EXPECT_TRUE(e.estimate().stale);
  ping(2.0);
  ping(1.6);
  ping(1.6);
  EXPECT_NEAR(e.estimate().scale, 2.0, 1e-9);
  const ScaleEstimate& s = ping(1.6);
  EXPECT_NEAR(s.scale, 1.6, 1e-9);
  EXPECT_FALSE(s.stale);
  EXPECT_EQ(s.resets, 1u);
  EXPECT_EQ(s.used, 15u);
}

// A new map id of the visual odometry, or stamps that go back (a bag that
// loops), restart the window; old ratios leave it after window_seconds.
TEST(ScaleEstimator, NewMapsTimeJumpsAndTheWindow) {
  ScaleEstimatorConfig c;
  c.window_seconds = 2.0;
  ScaleEstimator e(c);
  const std::vector<double> two = {2.0, 2.02, 1.98, 2.01, 1.99};
  e.update(10.0, two, 1);
  ASSERT_TRUE(e.estimate().valid);
  EXPECT_EQ(e.update(10.1, two, 2).resets, 1u);
  EXPECT_EQ(e.estimate().used, 5u);
  EXPECT_EQ(e.update(5.0, two, 2).resets, 2u);
  e.update(6.0, two, 2);
  EXPECT_EQ(e.estimate().used, 10u);
  EXPECT_EQ(e.update(7.5, two, 2).used, 10u);  // the ratios of 5.0 s left
  c.confidence = 1.5;
  EXPECT_THROW(ScaleEstimator{c}, std::invalid_argument);
}

// With a half-life of 1 s, five ratios of 1.0 a second old weigh 0.5 each and
// five of 2.0 now weigh 1: from the median 1.5 and the MAD 0.5 the interval
// keeps all ten; the weighted mean is (2.5 + 10) / 7.5 = 5 / 3 and the
// weighted deviation sqrt((2.5 (2/3)^2 + 5 (1/3)^2) / 7.5) = sqrt(2) / 3. Weighed
// alike (half_life 0) they give 1.5 and 0.5.
TEST(ScaleEstimator, OlderRatiosWeighLessByTheHandComputedHalfLife) {
  ScaleEstimatorConfig c;
  c.jump_fraction = 100.0;  // the second batch is no jump here
  c.half_life = 1.0;
  ScaleEstimator weighted(c);
  c.half_life = 0.0;
  ScaleEstimator alike(c);
  for (ScaleEstimator* e : {&weighted, &alike}) {
    e->update(10.0, {1.0, 1.0, 1.0, 1.0, 1.0});
    e->update(11.0, {2.0, 2.0, 2.0, 2.0, 2.0});
  }
  EXPECT_NEAR(weighted.estimate().scale, 5.0 / 3.0, 1e-12);
  EXPECT_NEAR(weighted.estimate().stddev, std::sqrt(2.0) / 3.0, 1e-12);
  EXPECT_EQ(weighted.estimate().used, 10u);
  EXPECT_NEAR(alike.estimate().scale, 1.5, 1e-12);
  EXPECT_NEAR(alike.estimate().stddev, 0.5, 1e-12);
  c.half_life = -1.0;
  EXPECT_THROW(ScaleEstimator{c}, std::invalid_argument);
}

// The visual scale drifts by 4 % in a step too small to count as a jump (10 %):
// with the default half-life the estimate is within 1 % of the new scale 2 s
// later; weighing the 5 s window alike it is still more than 1 % off.
TEST(ScaleEstimator, FollowsASmallStepOfTheVisualScale) {
  ScaleEstimatorConfig c;
  ScaleEstimator weighted(c);
  c.half_life = 0.0;
  ScaleEstimator alike(c);
  for (ScaleEstimator* e : {&weighted, &alike}) {
    for (int k = 0; k < 120; ++k) {
      const double v = k < 100 ? 2.0 : 2.08;
      e->update(0.1 * k, {v * 0.99, v, v * 1.01, v * 0.995, v * 1.005});
    }
  }
  EXPECT_EQ(weighted.estimate().resets, 0u);
  EXPECT_NEAR(weighted.estimate().scale, 2.08, 0.01 * 2.08);
  EXPECT_GT(std::abs(alike.estimate().scale - 2.08), 0.01 * 2.08);
}
