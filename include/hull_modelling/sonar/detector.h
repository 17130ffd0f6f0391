#pragma once

// The returns of one sonar ping: the polar image is despeckled, each beam is
// searched from near to far with a CFAR detector for its closest reliable
// return (above the intensity gate, beyond the minimum range), which is placed
// on the sonar's zero-elevation plane (the hull taken as locally flat: at range
// r the height error is at most r sin(aperture / 2)); returns far from the
// median range of their neighbouring beams are dropped. The image is decoded
// and despeckled only as far as the beams still searched need it.

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/sonar/cfar.h"
#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace sonar {

struct DetectorConfig {
  /// Median filter over this many range bins x beams (odd; 1 x 1: off).
  int speckle_range_bins = 3;
  int speckle_beams = 3;
  /// The CFAR detector (smallest-of, 40 training and 10 guard cells, false-
  /// alarm rate 0.1, as a well-known open sonar SLAM stack uses). Its training
  /// and guard windows are given in metres below, as cells of each ping's own
  /// bin spacing (a sonar's bins range from millimetres at short range settings
  /// to centimetres); with a length of 0 the cell counts of `cfar` are used as
  /// they are.
  CfarConfig cfar;
  /// m, all training cells (half on each side); 0.8 m: 40 cells of 2 cm.
  float cfar_training_length = 0.8f;
  /// m, all guard cells; 0.2 m: 10 cells of 2 cm.
  float cfar_guard_length = 0.2f;
  /// The samples are echo amplitudes to this power (a sonar's display gamma:
  /// the Oculus sends its gamma correction, 127 of 255, about 0.5; 1: linear
  /// amplitudes; 2: power). The CFAR tests their power, the samples to
  /// 2 / sample_gamma (its `power`), for which its false-alarm rate holds.
  float sample_gamma = 0.5f;
  /// A detection also needs this intensity (8-bit scale, decodeIntensities).
  /// 80: at a 2 m standoff the beams at the fan's edges meet the shell 50-70
  /// degrees off its normal and their echoes are weak (bench_sonar:
  /// completeness 0.906 there, 0.888 at 100); on the real Oculus pings all 256
  /// beams keep a return (240 at 65, where the surface's ragged leading edge
  /// trips the outlier window). A sonar kept level that meets the hull
  /// obliquely wants it higher: an oblique echo's weak leading edge comes
  /// from the top or bottom of the fan, and on the zero-elevation plane it is
  /// placed too near (voxel precision 0.42 at 80, 0.56 at 100).
  float min_intensity = 80.0f;
  /// m; nearer bins (the near-field ringing) are not searched.
  float min_range = 0.3f;
  /// Outlier window: beams in it (odd, centred on the beam; 1: off), the
  /// largest distance from their median range, m, and the fewest returns in it
  /// for a return to be kept (an isolated return is an outlier too).
  int window_beams = 11;
  float window_tolerance = 0.10f;
  int window_min_returns = 3;
  /// m, added along the sonar's x (up) to each point.
  float vertical_offset = 0.0f;

  /// Throws std::invalid_argument naming the first bad value.
  void validate() const;
};

struct BeamReturn {
  uint32_t beam = 0;
  uint32_t bin = 0;
  float range = 0.0f;                               ///< m
  float intensity = 0.0f;                           ///< despeckled, 8-bit scale
  Eigen::Vector3f point = Eigen::Vector3f::Zero();  ///< sonar frame, zero-elevation plane
};

struct DetectionStats {
  size_t beams = 0;
  size_t detected = 0;  ///< beams with a return before the window filter
  size_t rejected_by_window = 0;
};

/// Buffers a caller keeps from ping to ping so that detect() allocates nothing.
struct DetectorScratch {
  std::vector<float> raw, image, lo, mid, hi, window, column, ca, cb, cc;
  std::vector<uint32_t> active;
  std::vector<uint8_t> gate;
  std::vector<size_t> hit;
};

class PingDetector {
 public:
  /// Throws std::invalid_argument for a bad config.
  explicit PingDetector(const DetectorConfig& config = DetectorConfig());

  const DetectorConfig& config() const { return config_; }

  /// The kept returns, by beam. Throws common::FormatError for a malformed ping
  /// (validatePing). Thread-safe.
  std::vector<BeamReturn> detect(const Ping& ping, DetectionStats* stats = nullptr,
                                 DetectorScratch* scratch = nullptr) const;

  /// The CFAR configuration for a ping of this range table (the windows in its cells).
  CfarConfig cfarFor(const std::vector<float>& ranges) const;

  /// The despeckled intensities of a ping (range-bin major, 8-bit scale).
  std::vector<float> despeckle(const std::vector<float>& image, size_t ranges, size_t beams) const;

 private:
  /// Range bins [r0, r1) of beams [b0, b1) of the despeckled image into out
  /// (both nr x nb, range-bin major).
  void despeckleRows(const float* image, size_t nr, size_t nb, size_t r0, size_t r1, size_t b0,
                     size_t b1, float* out, DetectorScratch* scratch) const;
  /// Beam b of the despeckled image into scratch->column (all bins): bins
  /// before `ready` from scratch->image, the others computed, decoding what
  /// scratch->raw does not hold (bins from `decoded` on).
  void despeckleColumn(const RowDecoder& decoder, size_t decoded, size_t nr, size_t nb, size_t b,
                       size_t ready, DetectorScratch* scratch) const;
  /// The detector for a configuration's cell counts, made once.
  std::shared_ptr<const Cfar> cfar(const CfarConfig& c) const;

  DetectorConfig config_;
  mutable std::mutex mutex_;  // guards cfars_
  mutable std::map<std::pair<int, int>, std::shared_ptr<const Cfar>> cfars_;
};

}  // namespace sonar
}  // namespace hull_modelling
