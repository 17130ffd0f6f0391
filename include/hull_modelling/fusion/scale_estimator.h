#pragma once

// The metric scale of monocular visual odometry from acoustic / visual distance
// ratios: a maximum-likelihood Gaussian fit over a sliding window of ratios
// (older ratios weighted down, as for a scale that drifts), in which ratios
// outside the confidence interval are rejected and the fit redone until no
// more are. A batch of too few ratios keeps the last estimate, marked
// stale; a run of batches that disagree with the estimate (the visual odometry
// changed its scale) or a new map id restarts the window.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

namespace hull_modelling {
namespace fusion {

struct ScaleEstimatorConfig {
  double window_seconds = 5.0;  ///< ratios older than this are dropped
  /// s: a ratio's weight halves with this age, so that the estimate follows the
  /// visual scale's drift; 0 weighs the window's ratios alike.
  double half_life = 1.0;
  size_t max_ratios = 5000;  ///< and the oldest beyond this many
  /// Two-sided confidence of the interval outside which ratios are rejected.
  double confidence = 0.95;
  /// A batch with fewer ratios than this leaves the estimate as it was (stale).
  size_t min_matches = 3;
  /// Fewest inliers in the window for an estimate.
  size_t min_inliers = 5;
  /// A batch disagrees when its median lies outside the interval and this
  /// relative distance from the estimate; this many in a row restart the window
  /// from them.
  double jump_fraction = 0.1;
  size_t jump_batches = 3;
  /// Throws std::invalid_argument naming the first bad value.
  void validate() const;
};

struct ScaleEstimate {
  bool valid = false;               ///< an estimate exists
  bool stale = true;                ///< the last batch did not update it
  double scale = 0.0;               ///< metric units per visual unit
  double stddev = 0.0;              ///< of the inlier ratios
  double lower = 0.0, upper = 0.0;  ///< the confidence interval of the ratios
  size_t used = 0;                  ///< inliers in the window
  size_t rejected = 0;              ///< outliers in the window
  uint32_t resets = 0;              ///< window restarts so far (jumps and new maps)
  double stamp = 0.0;               ///< of the last batch that updated it
};

class ScaleEstimator {
 public:
  /// Throws std::invalid_argument for a bad config.
  explicit ScaleEstimator(const ScaleEstimatorConfig& config = ScaleEstimatorConfig());

  /// Adds the ratios of one ping (non-finite and non-positive ones are ignored)
  /// from the visual map `map_id`, and refits. Stamps that go back restart the
  /// window (a replayed bag that loops).
  const ScaleEstimate& update(double stamp, const std::vector<double>& ratios, uint32_t map_id = 0);
  const ScaleEstimate& estimate() const { return estimate_; }
  void reset();

  const ScaleEstimatorConfig& config() const { return config_; }

  /// The two-sided standard normal quantile of a confidence, e.g. 1.95996 at 0.95.
  static double normalQuantile(double confidence);

 private:
  struct Ratio {
    double stamp;
    double value;
  };
  void restart();
  void fit(double stamp);

  ScaleEstimatorConfig config_;
  double z_;
  std::deque<Ratio> window_;
  std::vector<Ratio> disagreeing_;
  size_t disagreeing_batches_ = 0;
  bool has_map_ = false;
  uint32_t map_id_ = 0;
  double last_stamp_ = 0.0;
  bool has_stamp_ = false;
  ScaleEstimate estimate_;
};

}  // namespace fusion
}  // namespace hull_modelling
