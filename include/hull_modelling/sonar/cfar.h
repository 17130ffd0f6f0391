#pragma once

// Constant false-alarm rate (CFAR) detection along one beam of a sonar image:
// the sample under test is a detection when it exceeds alpha times the noise
// level estimated from the training cells on either side of it (guard cells
// next to it left out). alpha follows from the false-alarm rate for
// exponentially distributed (square-law) noise:
//   cell averaging (CA): the mean of all training cells,
//     Pfa = (1 + alpha / N)^-N;
//   smallest-of (SO) / greatest-of (GO): the smaller / larger of the means of
//     the leading and the lagging half (n cells each),
//     Pfa_SO = 2 sum_{k<n} C(n-1+k, k) (2 + alpha/n)^-(n+k), Pfa_GO = 2 (1 + alpha/n)^-n - Pfa_SO;
//   ordered statistic (OS): the k-th smallest of the N training cells,
//     Pfa = prod_{i<k} (N - i) / (N - i + alpha).
// Near the ends of a beam the cells that exist are used, with alpha for that
// many cells: SO and GO fall back to cell averaging over the one complete half
// (or over all cells when neither half is complete). Samples that are not
// square-law (amplitudes, or amplitudes through a display gamma) are raised to
// `power` first, so that these statistics hold.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hull_modelling {
namespace sonar {

enum class CfarKind { kCellAveraging, kSmallestOf, kGreatestOf, kOrderedStatistic };

/// "ca", "so", "go", "os"; parseCfarKind throws std::invalid_argument on others.
const char* cfarKindName(CfarKind kind);
CfarKind parseCfarKind(const std::string& name);

struct CfarConfig {
  CfarKind kind = CfarKind::kSmallestOf;
  /// Training cells in all, half on each side of the cell under test.
  int training_cells = 40;
  /// Guard cells in all, half on each side, between it and the training cells.
  int guard_cells = 10;
  double false_alarm_rate = 0.1;
  /// OS: the order statistic used, as a fraction of the training cells (3/4).
  double os_rank = 0.75;
  /// The samples are tested raised to this power: 1 for power (square-law)
  /// samples, 2 for amplitudes, 2 / gamma for amplitudes to the power gamma.
  double power = 1.0;

  /// Throws std::invalid_argument naming the first bad value: training_cells
  /// even and >= 2, guard_cells even and >= 0, false_alarm_rate in (0, 1),
  /// os_rank in (0, 1], power in (0, 8].
  void validate() const;
};

/// alpha for `cells` training cells in all (both halves for CA and OS; for SO and
/// GO the cells of each half, `cells` / 2, with both halves present, or of the one
/// half when `one_sided`). Throws std::invalid_argument for a bad config or
/// cells < 1.
double cfarThresholdFactor(const CfarConfig& config, int cells, bool one_sided = false);

/// A detector for series up to any length; the factors for every cell count are
/// computed once.
class Cfar {
 public:
  /// Throws std::invalid_argument for a bad config.
  explicit Cfar(const CfarConfig& config);

  const CfarConfig& config() const { return config_; }

  /// The threshold for sample i of x[0], x[stride], ..., x[(n-1) stride], in
  /// the samples' units (alpha times the noise estimate, in power); +infinity
  /// when no training cell exists.
  float threshold(const float* x, size_t n, size_t stride, size_t i) const;

  /// The first sample from `first` on that exceeds both its threshold and
  /// `min_value`, or n when none does. Only the training cells of the samples
  /// above `min_value` are summed (few are). Only samples before `end` are
  /// tested (the series is still n long: the thresholds of samples before `end`
  /// read up to `reach()` samples past them).
  size_t firstDetection(const float* x, size_t n, size_t stride, size_t first, float min_value,
                        size_t end = static_cast<size_t>(-1)) const;

  /// How many samples past the one under test its threshold reads.
  size_t reach() const { return static_cast<size_t>(half_guard_ + half_training_); }

  /// Whether each sample exceeds its threshold (hits[i] = 1), for samples from
  /// `first` on; samples before `first` are 0.
  void detect(const float* x, size_t n, size_t stride, std::vector<uint8_t>* hits,
              size_t first = 0) const;

 private:
  // A sample raised to the power (negative samples count as 0): from a table
  // on a 1/16 grid up to 256 (exact at integers), std::pow beyond.
  float lin(float v) const {
    if (table_.empty()) return v;
    if (!(v > 0.0f)) return 0.0f;
    if (v >= 256.0f) return static_cast<float>(std::pow(v, config_.power));
    const float u = v * kTableSteps;
    const size_t i = static_cast<size_t>(u);
    return table_[i] + (u - i) * (table_[i + 1] - table_[i]);
  }
  static constexpr float kTableSteps = 16.0f;

  // The training cells of sample i: [lead_lo, lead_hi) and [lag_lo, lag_hi).
  struct Window {
    size_t lead_lo = 0, lead_hi = 0, lag_lo = 0, lag_hi = 0;
  };
  Window window(size_t n, size_t i) const;
  // The threshold from the sums of the two halves (CA, SO, GO).
  float fromSums(const Window& w, double lead, double lag) const;
  float orderedThreshold(const float* x, size_t stride, const Window& w,
                         std::vector<float>* cells) const;
  // The threshold of sample i: from the running sums `prefix` (CA, SO, GO; when
  // null, the training cells are summed) or the training cells themselves (OS,
  // `cells` a buffer).
  float thresholdAt(const float* x, size_t n, size_t stride, size_t i, const double* prefix,
                    size_t prefix_stride, std::vector<float>* cells) const;
  // prefix[k] = x[0] + ... + x[k - 1], k in [0, n]; empty for OS.
  std::vector<double> runningSums(const float* x, size_t n, size_t stride) const;

  CfarConfig config_;
  int half_training_ = 0, half_guard_ = 0;
  std::vector<double> ca_;    ///< alpha of cell averaging by cell count
  std::vector<double> os_;    ///< alpha of OS by cell count
  double halves_ = 0.0;       ///< alpha of SO or GO with both halves complete
  std::vector<float> table_;  ///< k / kTableSteps to the power, k <= 256 kTableSteps; empty at 1
};

}  // namespace sonar
}  // namespace hull_modelling
