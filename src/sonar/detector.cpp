#include "hull_modelling/sonar/detector.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hull_modelling {
namespace sonar {

namespace {

// Branch-free (min and max): speckle makes the order of neighbours random. By
// value, unlike std::min and std::max, so that the loops below vectorise.
inline float mx(float a, float b) { return a > b ? a : b; }
inline float mn(float a, float b) { return a < b ? a : b; }
inline float median3(float a, float b, float c) { return mx(mn(a, b), mn(mx(a, b), c)); }

// The end of the run of beams that starts at beams[i]: short gaps are filled
// (a longer loop is cheaper than another one).
size_t runEnd(const std::vector<uint32_t>& beams, size_t i) {
  constexpr uint32_t kGap = 8;
  size_t j = i + 1;
  while (j < beams.size() && beams[j] - beams[j - 1] <= kGap) ++j;
  return j;
}

// The upper median of v[0, n) (v is reordered): small windows by insertion.
float medianOf(float* v, size_t n) {
  if (n > 16) {
    std::nth_element(v, v + n / 2, v + n);
    return v[n / 2];
  }
  for (size_t i = 1; i < n; ++i) {
    const float x = v[i];
    size_t j = i;
    for (; j > 0 && v[j - 1] > x; --j) v[j] = v[j - 1];
    v[j] = x;
  }
  return v[n / 2];
}

// The median of the window of half sizes hr x hb around (r, b), clipped at the
// image's edges.
float clippedMedian(const float* image, size_t nr, size_t nb, size_t r, size_t b, size_t hr,
                    size_t hb, std::vector<float>* window) {
  window->clear();
  for (size_t rr = r > hr ? r - hr : 0; rr <= std::min(nr - 1, r + hr); ++rr) {
    const float* row = image + rr * nb;
    for (size_t bb = b > hb ? b - hb : 0; bb <= std::min(nb - 1, b + hb); ++bb) {
      window->push_back(row[bb]);
    }
  }
  return medianOf(window->data(), window->size());
}

// Each column of three samples sorted: lo <= mid <= hi.
void sortColumns(const float* __restrict a, const float* __restrict b, const float* __restrict c,
                 size_t n, float* __restrict lo, float* __restrict mid, float* __restrict hi) {
  for (size_t k = 0; k < n; ++k) {
    const float l1 = mn(a[k], b[k]), h1 = mx(a[k], b[k]);
    const float l2 = mn(h1, c[k]);
    hi[k] = mx(h1, c[k]);
    lo[k] = mn(l1, l2);
    mid[k] = mx(l1, l2);
  }
}

// The median of the nine samples of three neighbouring sorted columns: the
// median of the largest low, the median middle and the smallest high. One
// pointer per neighbour, so that the compiler keeps the loads apart and
// vectorises the loop; out[k] is the median around column k + 1.
void medianOfColumns(const float* __restrict lo, const float* __restrict mid,
                     const float* __restrict hi, size_t n, float* __restrict out) {
  const float *l0 = lo, *l1 = lo + 1, *l2 = lo + 2;
  const float *m0 = mid, *m1 = mid + 1, *m2 = mid + 2;
  const float *h0 = hi, *h1 = hi + 1, *h2 = hi + 2;
  for (size_t k = 0; k + 2 < n; ++k) {
    const float l = mx(mx(l0[k], l1[k]), l2[k]);
    const float m = median3(m0[k], m1[k], m2[k]);
    const float h = mn(mn(h0[k], h1[k]), h2[k]);
    out[k] = median3(l, m, h);
  }
}

// The 3 x 3 median of row r (0 < r < nr - 1), beams [b0, b1); the first and
// last beam take the median of their clipped window.
void median3x3Row(const float* image, size_t nr, size_t nb, size_t r, size_t b0, size_t b1,
                  float* out, DetectorScratch* s) {
  s->lo.resize(nb);
  s->mid.resize(nb);
  s->hi.resize(nb);
  const size_t k0 = b0 > 0 ? b0 - 1 : 0, k1 = std::min(nb, b1 + 1);
  sortColumns(image + (r - 1) * nb + k0, image + r * nb + k0, image + (r + 1) * nb + k0, k1 - k0,
              s->lo.data(), s->mid.data(), s->hi.data());
  // Beams k0 + 1 .. k1 - 2 have both neighbours.
  float* o = out + r * nb;
  medianOfColumns(s->lo.data(), s->mid.data(), s->hi.data(), k1 - k0, o + k0 + 1);
  // The first and last beam: the median of the six samples their window holds.
  const auto edge = [&](size_t b, size_t inner) {
    float w[6] = {image[(r - 1) * nb + b],     image[r * nb + b],     image[(r + 1) * nb + b],
                  image[(r - 1) * nb + inner], image[r * nb + inner], image[(r + 1) * nb + inner]};
    return medianOf(w, 6);
  };
  if (b0 == 0) o[0] = edge(0, 1);
  if (b1 == nb) o[nb - 1] = edge(nb - 1, nb - 2);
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
  if (!(sample_gamma >= 0.25f && sample_gamma <= 4.0f)) {
    throw std::invalid_argument("sonar detector: sample_gamma must be in [0.25, 4]");
  }
  if (!std::isfinite(vertical_offset)) {
    throw std::invalid_argument("sonar detector: vertical_offset must be a number");
  }
}

PingDetector::PingDetector(const DetectorConfig& config) : config_((config.validate(), config)) {}

CfarConfig PingDetector::cfarFor(const std::vector<float>& ranges) const {
  CfarConfig c = config_.cfar;
  c.power = 2.0 / config_.sample_gamma;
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
  std::vector<float> out(image.size());
  DetectorScratch scratch;
  despeckleRows(image.data(), ranges, beams, 0, ranges, 0, beams, out.data(), &scratch);
  return out;
}

void PingDetector::despeckleRows(const float* image, size_t nr, size_t nb, size_t r0, size_t r1,
                                 size_t b0, size_t b1, float* out, DetectorScratch* s) const {
  const size_t hr = static_cast<size_t>(config_.speckle_range_bins / 2);
  const size_t hb = static_cast<size_t>(config_.speckle_beams / 2);
  for (size_t r = r0; r < r1; ++r) {
    if (hr == 0 && hb == 0) {
      std::copy(image + r * nb + b0, image + r * nb + b1, out + r * nb + b0);
    } else if (hr == 1 && hb == 1 && r > 0 && r + 1 < nr && nb >= 3) {
      median3x3Row(image, nr, nb, r, b0, b1, out, s);
    } else {
      for (size_t b = b0; b < b1; ++b) {
        out[r * nb + b] = clippedMedian(image, nr, nb, r, b, hr, hb, &s->window);
      }
    }
  }
}

void PingDetector::despeckleColumn(const RowDecoder& decoder, size_t decoded, size_t nr, size_t nb,
                                   size_t b, size_t ready, DetectorScratch* s) const {
  const size_t hr = static_cast<size_t>(config_.speckle_range_bins / 2);
  const size_t hb = static_cast<size_t>(config_.speckle_beams / 2);
  const float* raw = s->raw.data();
  s->column.resize(nr);
  float* column = s->column.data();
  for (size_t r = 0; r < ready; ++r) column[r] = s->image[r * nb + b];
  if (ready >= nr) return;
  if (!(hr == 1 && hb == 1 && b > 0 && b + 1 < nb && nr >= 3)) {
    decoder.decode(decoded, nr, b > hb ? b - hb : 0, b + hb + 1, s->raw.data());
    for (size_t r = ready; r < nr; ++r) {
      column[r] = clippedMedian(raw, nr, nb, r, b, hr, hb, &s->window);
    }
    return;
  }
  // The 3 x 3 median with the roles of range and beam swapped: the three beams
  // of each bin, decoded straight into contiguous buffers, sorted, then the
  // median over three neighbouring bins.
  const size_t r0 = ready > 0 ? ready - 1 : 0, n = nr - r0;
  std::vector<float>* beams[3] = {&s->ca, &s->cb, &s->cc};
  for (int c = 0; c < 3; ++c) {
    std::vector<float>& v = *beams[c];
    v.resize(n);
    const size_t beam = b + c - 1;
    size_t r = r0;
    for (; r < std::min(decoded, nr); ++r) v[r - r0] = raw[r * nb + beam];
    decoder.decodeBeam(beam, r, nr, v.data() + (r - r0));
  }
  for (std::vector<float>* v : {&s->lo, &s->mid, &s->hi}) v->resize(n);
  sortColumns(s->ca.data(), s->cb.data(), s->cc.data(), n, s->lo.data(), s->mid.data(),
              s->hi.data());
  medianOfColumns(s->lo.data(), s->mid.data(), s->hi.data(), n, column + r0 + 1);
  // The first and last bins: the median of the six samples their window holds.
  const auto edge = [&](size_t k0) {
    float w[6] = {s->ca[k0], s->cb[k0], s->cc[k0], s->ca[k0 + 1], s->cb[k0 + 1], s->cc[k0 + 1]};
    return medianOf(w, 6);
  };
  if (ready == 0) column[0] = edge(0);
  column[nr - 1] = edge(n - 2);
}

std::vector<BeamReturn> PingDetector::detect(const Ping& ping, DetectionStats* stats,
                                             DetectorScratch* scratch) const {
  DetectorScratch local;
  DetectorScratch& s = scratch != nullptr ? *scratch : local;
  const RowDecoder decoder(ping);  // validates
  const size_t nr = ping.ranges.size(), nb = ping.beam_count;
  s.raw.resize(nr * nb);
  s.image.resize(nr * nb);
  const float* image = s.image.data();
  const size_t first = static_cast<size_t>(
      std::lower_bound(ping.ranges.begin(), ping.ranges.end(), config_.min_range) -
      ping.ranges.begin());
  const std::shared_ptr<const Cfar> cfar = this->cfar(cfarFor(ping.ranges));

  // The beams still searched, and each beam's first detection (nr: none).
  s.active.clear();
  s.hit.assign(nb, nr);
  for (size_t b = 0; b < nb; ++b) {
    const Eigen::Vector3f& d = ping.beam_directions[b];
    // The zero-elevation plane is x = 0; a beam straight up or down has no place in it.
    if (Eigen::Vector2f(d.y(), d.z()).norm() > 1e-6f) s.active.push_back(static_cast<uint32_t>(b));
  }

  // The image is decoded and despeckled a block of bins at a time, only
  // as far as the beams still searched need it, and only in their columns (the
  // beams searched only shrink, so the rows done before hold every column
  // needed now).
  const size_t hr = static_cast<size_t>(config_.speckle_range_bins / 2);
  const size_t hb = static_cast<size_t>(config_.speckle_beams / 2);
  size_t decoded = 0, ready = 0;
  const auto prepare = [&](size_t upto) {
    upto = std::min(upto, nr);
    if (upto <= ready) return;
    const size_t raw_upto = std::min(nr, upto + hr);
    for (size_t i = 0; i < s.active.size();) {
      const size_t j = runEnd(s.active, i);
      const size_t b0 = s.active[i], b1 = s.active[j - 1] + 1;
      decoder.decode(decoded, raw_upto, b0 > hb ? b0 - hb : 0, b1 + hb, s.raw.data());
      despeckleRows(s.raw.data(), nr, nb, ready, upto, b0, b1, s.image.data(), &s);
      i = j;
    }
    decoded = std::max(decoded, raw_upto);
    ready = upto;
  };
  // A beam without a return (yet) is finished down its own column.
  const auto finishColumn = [&](uint32_t b, size_t from) {
    despeckleColumn(decoder, decoded, nr, nb, b, ready, &s);
    const float* column = s.column.data();
    const size_t r = cfar->firstDetection(column, nr, 1, from, config_.min_intensity);
    s.hit[b] = r;
    if (r < nr) s.image[r * nb + b] = column[r];
  };
  constexpr size_t kBlock = 32;
  for (size_t begin = first; begin < nr && !s.active.empty(); begin += kBlock) {
    const size_t end = std::min(nr, begin + kBlock);
    prepare(end + cfar->reach());
    // Which beams reach the intensity gate in the block at all: most do not
    // (the water column), and their CFAR tests are skipped.
    s.gate.assign(nb, 0);
    uint8_t* __restrict gate = s.gate.data();
    for (size_t i = 0; i < s.active.size();) {
      const size_t j = runEnd(s.active, i);
      const size_t b0 = s.active[i], b1 = s.active[j - 1] + 1;
      for (size_t r = begin; r < end; ++r) {
        const float* __restrict row = image + r * nb;
        for (size_t b = b0; b < b1; ++b) gate[b] |= row[b] >= config_.min_intensity;
      }
      i = j;
    }
    size_t still = 0;
    for (const uint32_t b : s.active) {
      if (gate[b] == 0) {
        s.active[still++] = b;
        continue;
      }
      const size_t r = cfar->firstDetection(image + b, nr, nb, begin, config_.min_intensity, end);
      if (r < nr) {
        s.hit[b] = r;
      } else {
        s.active[still++] = b;
      }
    }
    s.active.resize(still);
    // Beams left alone or in pairs (the others have their returns) cost less
    // down their own column, in contiguous buffers, than a row each; runs of
    // more go on by rows.
    still = 0;
    for (size_t i = 0; i < s.active.size();) {
      const size_t j = runEnd(s.active, i);
      for (size_t k = i; k < j; ++k) {
        if (j - i <= 2 && end < nr) {
          finishColumn(s.active[k], end);
        } else {
          s.active[still++] = s.active[k];
        }
      }
      i = j;
    }
    s.active.resize(still);
  }

  // Each beam's closest reliable return.
  std::vector<BeamReturn> found;
  for (size_t b = 0; b < nb; ++b) {
    const size_t r = s.hit[b];
    if (r >= nr) continue;
    const Eigen::Vector3f& d = ping.beam_directions[b];
    BeamReturn ret;
    ret.beam = static_cast<uint32_t>(b);
    ret.bin = static_cast<uint32_t>(r);
    ret.range = ping.ranges[r];
    ret.intensity = image[r * nb + b];
    const Eigen::Vector2f u = Eigen::Vector2f(d.y(), d.z()).normalized() * ret.range;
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
        const float median = medianOf(ranges.data(), ranges.size());
        keep = std::abs(found[i].range - median) <= config_.window_tolerance;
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
