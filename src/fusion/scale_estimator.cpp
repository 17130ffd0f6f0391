#include "hull_modelling/fusion/scale_estimator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hull_modelling {
namespace fusion {

namespace {

double median(std::vector<double> v) {
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  if (v.size() % 2) return v[h];
  return 0.5 * (v[h] + *std::max_element(v.begin(), v.begin() + h));
}

}  // namespace

void ScaleEstimatorConfig::validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("scale estimator: " + what);
  };
  if (!(window_seconds > 0)) fail("window_seconds must be positive");
  if (!(half_life >= 0)) fail("half_life must be 0 (off) or positive");
  if (max_ratios < 1) fail("max_ratios must be at least 1");
  if (!(confidence > 0 && confidence < 1)) fail("confidence must be in (0, 1)");
  if (min_matches < 1) fail("min_matches must be at least 1");
  if (min_inliers < 2) fail("min_inliers must be at least 2");
  if (!(jump_fraction > 0)) fail("jump_fraction must be positive");
  if (jump_batches < 1) fail("jump_batches must be at least 1");
}

double ScaleEstimator::normalQuantile(double confidence) {
  if (!(confidence > 0 && confidence < 1)) {
    throw std::invalid_argument("a confidence must be in (0, 1)");
  }
  // Newton's method on the two-sided tail: erfc(z / sqrt 2) = 1 - confidence.
  const double tail = 1.0 - confidence;
  double z = 1.0;
  for (int i = 0; i < 100; ++i) {
    const double f = std::erfc(z / std::sqrt(2.0)) - tail;
    const double df = -std::sqrt(2.0 / M_PI) * std::exp(-0.5 * z * z);
    const double step = f / df;
    z = std::max(1e-9, z - step);
    if (std::abs(step) < 1e-12) break;
  }
  return z;
}

ScaleEstimator::ScaleEstimator(const ScaleEstimatorConfig& config) : config_(config) {
  config_.validate();
  z_ = normalQuantile(config_.confidence);
}

void ScaleEstimator::reset() {
  window_.clear();
  disagreeing_.clear();
  disagreeing_batches_ = 0;
  has_map_ = false;
  has_stamp_ = false;
  estimate_ = ScaleEstimate();
}

void ScaleEstimator::restart() {
  const uint32_t resets = estimate_.resets + 1;
  window_.clear();
  disagreeing_.clear();
  disagreeing_batches_ = 0;
  estimate_ = ScaleEstimate();
  estimate_.resets = resets;
}

const ScaleEstimate& ScaleEstimator::update(double stamp, const std::vector<double>& ratios,
                                            uint32_t map_id) {
  if ((has_map_ && map_id != map_id_) || (has_stamp_ && stamp < last_stamp_)) restart();
  has_map_ = true;
  map_id_ = map_id;
  has_stamp_ = true;
  last_stamp_ = stamp;
  while (!window_.empty() && window_.front().stamp < stamp - config_.window_seconds) {
    window_.pop_front();
  }
  std::vector<double> batch;
  for (double r : ratios) {
    if (std::isfinite(r) && r > 0) batch.push_back(r);
  }
  estimate_.stale = true;
  if (batch.size() < config_.min_matches) return estimate_;

  if (estimate_.valid) {
    const double m = median(batch);
    const bool outside = m < estimate_.lower || m > estimate_.upper;
    if (outside && std::abs(m - estimate_.scale) > config_.jump_fraction * estimate_.scale) {
      // Held aside: a jump of the visual scale, or a bad batch.
      for (double r : batch) disagreeing_.push_back({stamp, r});
      if (++disagreeing_batches_ < config_.jump_batches) return estimate_;
      std::vector<Ratio> recent = std::move(disagreeing_);
      restart();
      window_.assign(recent.begin(), recent.end());
      fit(stamp);
      return estimate_;
    }
    disagreeing_.clear();
    disagreeing_batches_ = 0;
  }
  for (double r : batch) window_.push_back({stamp, r});
  while (window_.size() > config_.max_ratios) window_.pop_front();
  fit(stamp);
  return estimate_;
}

void ScaleEstimator::fit(double stamp) {
  std::vector<double> all, weight;
  all.reserve(window_.size());
  weight.reserve(window_.size());
  for (const Ratio& r : window_) {
    all.push_back(r.value);
    // The visual scale drifts: older ratios count less.
    weight.push_back(config_.half_life > 0 ? std::exp2(-(stamp - r.stamp) / config_.half_life)
                                           : 1.0);
  }
  if (all.size() < config_.min_inliers) return;
  // Start from the median and the MAD, then refit the weighted Gaussian on the
  // ratios within the interval until the inliers no longer change.
  double mean = median(all);
  std::vector<double> dev(all.size());
  for (size_t i = 0; i < all.size(); ++i) dev[i] = std::abs(all[i] - mean);
  double sigma = 1.4826 * median(dev);
  size_t inliers = 0;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double lo = mean - z_ * sigma, hi = mean + z_ * sigma;
    double sum = 0.0, sum_w = 0.0, sum2 = 0.0;
    size_t n = 0;
    for (size_t i = 0; i < all.size(); ++i) {
      if (all[i] < lo || all[i] > hi) continue;
      sum += weight[i] * all[i];
      sum_w += weight[i];
      ++n;
    }
    if (n < config_.min_inliers) return;  // no estimate from this window
    const double m = sum / sum_w;
    for (size_t i = 0; i < all.size(); ++i) {
      if (all[i] >= lo && all[i] <= hi) sum2 += weight[i] * (all[i] - m) * (all[i] - m);
    }
    const double s = std::sqrt(sum2 / sum_w);  // the maximum-likelihood deviation
    const bool settled = n == inliers && std::abs(m - mean) <= 1e-12 * std::abs(m);
    mean = m;
    sigma = s;
    inliers = n;
    if (settled) break;
  }
  estimate_.valid = true;
  estimate_.stale = false;
  estimate_.scale = mean;
  estimate_.stddev = sigma;
  estimate_.lower = mean - z_ * sigma;
  estimate_.upper = mean + z_ * sigma;
  estimate_.used = inliers;
  estimate_.rejected = all.size() - inliers;
  estimate_.stamp = stamp;
}

}  // namespace fusion
}  // namespace hull_modelling
