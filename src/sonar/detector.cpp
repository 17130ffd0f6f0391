#include "hull_modelling/sonar/detector.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hull_modelling {
namespace sonar {

namespace {

// Branch-free (min and max): speckle makes the order of neighbours random.
inline void sort2(float& a, float& b) {
  const float lo = std::min(a, b), hi = std::max(a, b);
  a = lo;
  b = hi;
}

inline float median3(float a, float b, float c) {
  return std::max(std::min(a, b), std::min(std::max(a, b), c));
}

// The 3 x 3 median: each column of three sorted, then the median of nine is the
// median of the largest low, the median middle and the smallest high. The
// border (a clipped window) takes the median of what it holds.
void median3x3(const std::vector<float>& image, size_t nr, size_t nb,
               std::vector<float>* out_vector, DetectorScratch* s) {
  std::vector<float>& out = *out_vector;
  out.resize(image.size());
  s->lo.resize(nb);
  s->mid.resize(nb);
  s->hi.resize(nb);
  // One row of sorted columns; no pointer here aliases another.
  float* __restrict lo = s->lo.data();
  float* __restrict mid = s->mid.data();
  float* __restrict hi = s->hi.data();
  for (size_t r = 1; r + 1 < nr; ++r) {
    const float* __restrict a = &image[(r - 1) * nb];
    const float* __restrict b = &image[r * nb];
    const float* __restrict c = &image[(r + 1) * nb];
    for (size_t k = 0; k < nb; ++k) {
      float x = a[k], y = b[k], z = c[k];
      sort2(x, y);
      sort2(y, z);
      sort2(x, y);
      lo[k] = x;
      mid[k] = y;
      hi[k] = z;
    }
    float* __restrict o = &out[r * nb];
    for (size_t k = 1; k + 1 < nb; ++k) {
      const float l = std::max({lo[k - 1], lo[k], lo[k + 1]});
      const float m = median3(mid[k - 1], mid[k], mid[k + 1]);
      const float h = std::min({hi[k - 1], hi[k], hi[k + 1]});
      o[k] = median3(l, m, h);
    }
  }
  // The border.
  std::vector<float> w;
  const auto clipped = [&](size_t r, size_t k) {
    w.clear();
    for (size_t rr = r > 0 ? r - 1 : 0; rr <= std::min(nr - 1, r + 1); ++rr) {
      for (size_t kk = k > 0 ? k - 1 : 0; kk <= std::min(nb - 1, k + 1); ++kk) {
        w.push_back(image[rr * nb + kk]);
      }
    }
    std::nth_element(w.begin(), w.begin() + w.size() / 2, w.end());
    out[r * nb + k] = w[w.size() / 2];
  };
  for (size_t k = 0; k < nb; ++k) {
    clipped(0, k);
    clipped(nr - 1, k);
  }
  for (size_t r = 1; r + 1 < nr; ++r) {
    clipped(r, 0);
    clipped(r, nb - 1);
  }
}

}  // namespace

void DetectorConfig::validate() const {
  const auto odd = [](int v) { return v >= 1 && v % 2 == 1; };
  if (!odd(speckle_range_bins) || !odd(speckle_beams)) {
    throw std::invalid_argument("sonar detector: speckle_range_bins and speckle_beams must be odd");
  }
  cfar.validate();
  if (!std::isfinite(min_intensity)) {
    throw std::invalid_argument("sonar detector: min_intensity must be a number");
  }
  if (!(min_range >= 0.0f)) throw std::invalid_argument("sonar detector: min_range must be >= 0");
  if (!odd(window_beams)) throw std::invalid_argument("sonar detector: window_beams must be odd");
  if (!(window_tolerance > 0.0f)) {
    throw std::invalid_argument("sonar detector: window_tolerance must be positive");
  }
  if (window_min_returns < 1 || window_min_returns > window_beams) {
    throw std::invalid_argument("sonar detector: window_min_returns must be in [1, window_beams]");
  }
  if (!(cfar_training_length >= 0.0f) || !(cfar_guard_length >= 0.0f)) {
    throw std::invalid_argument(
        "sonar detector: cfar_training_length and cfar_guard_length must be >= 0");
  }
  if (!std::isfinite(vertical_offset)) {
    throw std::invalid_argument("sonar detector: vertical_offset must be a number");
  }
}

PingDetector::PingDetector(const DetectorConfig& config) : config_((config.validate(), config)) {}

CfarConfig PingDetector::cfarFor(const std::vector<float>& ranges) const {
  CfarConfig c = config_.cfar;
  if (ranges.size() < 2) return c;
  const double bin = (ranges.back() - ranges.front()) / (ranges.size() - 1.0);
  // An even number of cells, half on each side.
  const auto cells = [&](float length, int at_least) {
    return std::max(at_least, 2 * static_cast<int>(std::lround(0.5 * length / bin)));
  };
  if (config_.cfar_training_length > 0.0f)
    c.training_cells = cells(config_.cfar_training_length, 2);
  if (config_.cfar_guard_length > 0.0f) c.guard_cells = cells(config_.cfar_guard_length, 0);
  return c;
}

std::shared_ptr<const Cfar> PingDetector::cfar(const CfarConfig& c) const {
  const std::pair<int, int> key(c.training_cells, c.guard_cells);
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = cfars_.find(key);
  if (it != cfars_.end()) return it->second;
  if (cfars_.size() >= 64) cfars_.clear();  // range settings change rarely
  auto made = std::make_shared<const Cfar>(c);
  cfars_.emplace(key, made);
  return made;
}

std::vector<float> PingDetector::despeckle(const std::vector<float>& image, size_t ranges,
                                           size_t beams) const {
  std::vector<float> out;
  DetectorScratch scratch;
  despeckleInto(image, ranges, beams, &out, &scratch);
  return out;
}

void PingDetector::despeckleInto(const std::vector<float>& image, size_t ranges, size_t beams,
                                 std::vector<float>* out_vector, DetectorScratch* scratch) const {
  const int hr = config_.speckle_range_bins / 2, hb = config_.speckle_beams / 2;
  if (hr == 0 && hb == 0) {
    *out_vector = image;
    return;
  }
  if (hr == 1 && hb == 1 && ranges >= 3 && beams >= 3) {
    median3x3(image, ranges, beams, out_vector, scratch);
    return;
  }
  const long long nr = static_cast<long long>(ranges), nb = static_cast<long long>(beams);
  std::vector<float>& out = *out_vector;
  out.resize(image.size());
  std::vector<float> window;
  window.reserve((2 * hr + 1) * (2 * hb + 1));
  for (long long r = 0; r < nr; ++r) {
    for (long long b = 0; b < nb; ++b) {
      // The window clipped at the image's edges.
      window.clear();
      for (long long rr = std::max(0LL, r - hr); rr <= std::min(nr - 1, r + hr); ++rr) {
        const float* row = &image[static_cast<size_t>(rr * nb)];
        for (long long bb = std::max(0LL, b - hb); bb <= std::min(nb - 1, b + hb); ++bb) {
          window.push_back(row[bb]);
        }
      }
      const size_t mid = window.size() / 2;
      std::nth_element(window.begin(), window.begin() + mid, window.end());
      out[static_cast<size_t>(r * nb + b)] = window[mid];
    }
  }
}

std::vector<BeamReturn> PingDetector::detect(const Ping& ping, DetectionStats* stats,
                                             DetectorScratch* scratch) const {
  DetectorScratch local;
  DetectorScratch& s = scratch != nullptr ? *scratch : local;
  decodeIntensities(ping, &s.raw);  // validates
  const size_t nr = ping.ranges.size(), nb = ping.beam_count;
  despeckleInto(s.raw, nr, nb, &s.image, &s);
  const std::vector<float>& image = s.image;
  const size_t first = static_cast<size_t>(
      std::lower_bound(ping.ranges.begin(), ping.ranges.end(), config_.min_range) -
      ping.ranges.begin());

  const std::shared_ptr<const Cfar> cfar = this->cfar(cfarFor(ping.ranges));
  // Running sums along range of every beam, row by row: prefix[r * nb + b] is
  // the sum of bins [0, r) of beam b.
  const bool sums = cfar->config().kind != CfarKind::kOrderedStatistic;
  if (sums) {
    s.prefix.resize((nr + 1) * nb);
    double* __restrict p = s.prefix.data();
    std::fill(p, p + nb, 0.0);
    for (size_t r = 0; r < nr; ++r) {
      const float* __restrict row = &image[r * nb];
      const double* __restrict above = p + r * nb;
      double* __restrict next = p + (r + 1) * nb;
      for (size_t b = 0; b < nb; ++b) next[b] = above[b] + row[b];
    }
  }

  // Each beam's closest reliable return.
  std::vector<BeamReturn> found;
  for (size_t b = 0; b < nb; ++b) {
    const Eigen::Vector3f& d = ping.beam_directions[b];
    const Eigen::Vector2f horizontal(d.y(), d.z());  // the zero-elevation plane: x = 0
    if (!(horizontal.norm() > 1e-6f)) continue;      // a beam straight up or down
    const float* column = image.data() + b;
    const size_t r = cfar->firstDetection(column, nr, nb, first, config_.min_intensity,
                                          sums ? s.prefix.data() + b : nullptr, nb);
    if (r >= nr) continue;
    BeamReturn ret;
    ret.beam = static_cast<uint32_t>(b);
    ret.bin = static_cast<uint32_t>(r);
    ret.range = ping.ranges[r];
    ret.intensity = column[r * nb];
    const Eigen::Vector2f u = horizontal.normalized() * ret.range;
    ret.point = Eigen::Vector3f(config_.vertical_offset, u.x(), u.y());
    found.push_back(ret);
  }

  // The moving window across neighbouring beams.
  std::vector<BeamReturn> kept;
  size_t rejected = 0;
  const int half = config_.window_beams / 2;
  if (half == 0 && config_.window_min_returns <= 1) {
    kept = found;
  } else {
    std::vector<float> ranges;
    for (size_t i = 0; i < found.size(); ++i) {
      const long long beam = found[i].beam;
      ranges.clear();
      for (size_t j = i; j-- > 0 && found[j].beam >= beam - half;) ranges.push_back(found[j].range);
      for (size_t j = i; j < found.size() && found[j].beam <= beam + half; ++j) {
        ranges.push_back(found[j].range);
      }
      bool keep = static_cast<int>(ranges.size()) >= config_.window_min_returns;
      if (keep) {
        const size_t mid = ranges.size() / 2;
        std::nth_element(ranges.begin(), ranges.begin() + mid, ranges.end());
        keep = std::abs(found[i].range - ranges[mid]) <= config_.window_tolerance;
      }
      if (keep) {
        kept.push_back(found[i]);
      } else {
        ++rejected;
      }
    }
  }
  if (stats != nullptr) {
    stats->beams = nb;
    stats->detected = found.size();
    stats->rejected_by_window = rejected;
  }
  return kept;
}

}  // namespace sonar
}  // namespace hull_modelling
