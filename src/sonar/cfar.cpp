#include "hull_modelling/sonar/cfar.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace hull_modelling {
namespace sonar {

namespace {

// Pfa of each kind as a function of alpha (decreasing), for `cells` as in
// cfarThresholdFactor.
double caPfa(double alpha, int n) { return std::pow(1.0 + alpha / n, -n); }

double soPfa(double alpha, int n) {
  // 2 sum_{k<n} C(n-1+k, k) (2 + alpha/n)^-(n+k), the binomial built up term by term.
  const double base = 2.0 + alpha / n;
  double sum = 0.0, c = 1.0;  // C(n-1+k, k), k = 0
  for (int k = 0; k < n; ++k) {
    if (k > 0) c *= static_cast<double>(n - 1 + k) / k;
    sum += c * std::pow(base, -(n + k));
  }
  return 2.0 * sum;
}

double goPfa(double alpha, int n) { return 2.0 * caPfa(alpha, n) - soPfa(alpha, n); }

double osPfa(double alpha, int n, int k) {
  double p = 1.0;
  for (int i = 0; i < k; ++i) p *= static_cast<double>(n - i) / (n - i + alpha);
  return p;
}

double caFactor(double pfa, int cells) { return cells * (std::pow(pfa, -1.0 / cells) - 1.0); }

int osOrder(double rank, int cells) {
  return std::clamp(static_cast<int>(std::ceil(rank * cells)), 1, cells);
}

// The alpha >= 0 at which the decreasing pfa(alpha) equals `target`, by bisection.
template <typename F>
double solve(F&& pfa, double target) {
  double lo = 0.0, hi = 1.0;
  while (pfa(hi) > target && hi < 1e12) hi *= 2.0;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (pfa(mid) > target ? lo : hi) = mid;
    if (hi - lo < 1e-12 * std::max(1.0, hi)) break;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

const char* cfarKindName(CfarKind kind) {
  switch (kind) {
    case CfarKind::kCellAveraging:
      return "ca";
    case CfarKind::kSmallestOf:
      return "so";
    case CfarKind::kGreatestOf:
      return "go";
    case CfarKind::kOrderedStatistic:
      return "os";
  }
  return "?";
}

CfarKind parseCfarKind(const std::string& name) {
  for (CfarKind k : {CfarKind::kCellAveraging, CfarKind::kSmallestOf, CfarKind::kGreatestOf,
                     CfarKind::kOrderedStatistic}) {
    if (name == cfarKindName(k)) return k;
  }
  throw std::invalid_argument("CFAR: unknown kind '" + name + "' (ca, so, go or os)");
}

void CfarConfig::validate() const {
  if (training_cells < 2 || training_cells % 2 != 0) {
    throw std::invalid_argument("CFAR: training_cells must be even and >= 2");
  }
  if (guard_cells < 0 || guard_cells % 2 != 0) {
    throw std::invalid_argument("CFAR: guard_cells must be even and >= 0");
  }
  if (!(false_alarm_rate > 0.0 && false_alarm_rate < 1.0)) {
    throw std::invalid_argument("CFAR: false_alarm_rate must be in (0, 1)");
  }
  if (!(os_rank > 0.0 && os_rank <= 1.0)) {
    throw std::invalid_argument("CFAR: os_rank must be in (0, 1]");
  }
  if (!(power > 0.0 && power <= 8.0)) {
    throw std::invalid_argument("CFAR: power must be in (0, 8]");
  }
}

double cfarThresholdFactor(const CfarConfig& c, int cells, bool one_sided) {
  c.validate();
  if (cells < 1) throw std::invalid_argument("CFAR: at least one training cell");
  const double pfa = c.false_alarm_rate;
  switch (c.kind) {
    case CfarKind::kCellAveraging:
      return caFactor(pfa, cells);
    case CfarKind::kSmallestOf:
    case CfarKind::kGreatestOf: {
      if (one_sided) return caFactor(pfa, cells);  // cell averaging over that half
      const int n = std::max(1, cells / 2);
      if (c.kind == CfarKind::kSmallestOf) {
        return solve([n](double a) { return soPfa(a, n); }, pfa);
      }
      return solve([n](double a) { return goPfa(a, n); }, pfa);
    }
    case CfarKind::kOrderedStatistic: {
      const int k = osOrder(c.os_rank, cells);
      return solve([cells, k](double a) { return osPfa(a, cells, k); }, pfa);
    }
  }
  return 0.0;
}

Cfar::Cfar(const CfarConfig& config) : config_(config) {
  config_.validate();
  half_training_ = config_.training_cells / 2;
  half_guard_ = config_.guard_cells / 2;
  const int n_max = config_.training_cells;
  ca_.assign(n_max + 1, 0.0);
  os_.assign(n_max + 1, 0.0);
  for (int n = 1; n <= n_max; ++n) {
    ca_[n] = caFactor(config_.false_alarm_rate, n);
    if (config_.kind == CfarKind::kOrderedStatistic) os_[n] = cfarThresholdFactor(config_, n);
  }
  if (config_.kind == CfarKind::kSmallestOf || config_.kind == CfarKind::kGreatestOf) {
    halves_ = cfarThresholdFactor(config_, n_max);
  }
  if (config_.power != 1.0) {
    table_.resize(static_cast<size_t>(256 * kTableSteps) + 1);
    for (size_t k = 0; k < table_.size(); ++k) {
      table_[k] = static_cast<float>(std::pow(k / static_cast<double>(kTableSteps), config_.power));
    }
  }
}

Cfar::Window Cfar::window(size_t n, size_t i) const {
  const long long ii = static_cast<long long>(i), nn = static_cast<long long>(n);
  const long long g = half_guard_, t = half_training_;
  Window w;
  w.lead_lo = static_cast<size_t>(std::max(0LL, ii - g - t));
  w.lead_hi = static_cast<size_t>(std::max(0LL, ii - g));
  w.lag_lo = static_cast<size_t>(std::min(nn, ii + g + 1));
  w.lag_hi = static_cast<size_t>(std::min(nn, ii + g + t + 1));
  return w;
}

float Cfar::fromSums(const Window& w, double lead, double lag) const {
  const int lead_n = static_cast<int>(w.lead_hi - w.lead_lo);
  const int lag_n = static_cast<int>(w.lag_hi - w.lag_lo);
  const int t = half_training_;
  if (lead_n + lag_n == 0) return std::numeric_limits<float>::infinity();
  if (config_.kind != CfarKind::kCellAveraging) {
    const bool lead_full = lead_n == t, lag_full = lag_n == t;
    if (lead_full && lag_full) {
      const double a = lead / t, b = lag / t;
      const double noise = config_.kind == CfarKind::kSmallestOf ? std::min(a, b) : std::max(a, b);
      return static_cast<float>(halves_ * noise);
    }
    if (lead_full || lag_full) {
      // One half alone: cell averaging over it.
      return static_cast<float>(ca_[t] * (lead_full ? lead : lag) / t);
    }
  }
  // Cell averaging, or neither half complete (a short series): the mean of all.
  return static_cast<float>(ca_[lead_n + lag_n] * (lead + lag) / (lead_n + lag_n));
}

float Cfar::orderedThreshold(const float* x, size_t stride, const Window& w,
                             std::vector<float>* cells) const {
  cells->clear();
  for (size_t k = w.lead_lo; k < w.lead_hi; ++k) cells->push_back(lin(x[k * stride]));
  for (size_t k = w.lag_lo; k < w.lag_hi; ++k) cells->push_back(lin(x[k * stride]));
  const int m = static_cast<int>(cells->size());
  if (m == 0) return std::numeric_limits<float>::infinity();
  const int k = osOrder(config_.os_rank, m);
  std::nth_element(cells->begin(), cells->begin() + (k - 1), cells->end());
  return static_cast<float>(os_[m] * (*cells)[k - 1]);
}

float Cfar::thresholdAt(const float* x, size_t n, size_t stride, size_t i, const double* prefix,
                        size_t prefix_stride, std::vector<float>* cells) const {
  const Window w = window(n, i);
  if (config_.kind == CfarKind::kOrderedStatistic) return orderedThreshold(x, stride, w, cells);
  const auto sum = [&](size_t lo, size_t hi) {
    if (prefix != nullptr) return prefix[hi * prefix_stride] - prefix[lo * prefix_stride];
    double total = 0.0;  // the same sum for samples on a grid (decodeIntensities)
    for (size_t k = lo; k < hi; ++k) total += lin(x[k * stride]);
    return total;
  };
  return fromSums(w, sum(w.lead_lo, w.lead_hi), sum(w.lag_lo, w.lag_hi));
}

std::vector<double> Cfar::runningSums(const float* x, size_t n, size_t stride) const {
  std::vector<double> prefix;
  if (config_.kind == CfarKind::kOrderedStatistic) return prefix;  // not used
  prefix.assign(n + 1, 0.0);
  for (size_t k = 0; k < n; ++k) prefix[k + 1] = prefix[k] + lin(x[k * stride]);
  return prefix;
}

float Cfar::threshold(const float* x, size_t n, size_t stride, size_t i) const {
  const std::vector<double> prefix = runningSums(x, n, stride);
  std::vector<float> cells;
  const float t = thresholdAt(x, n, stride, i, prefix.data(), 1, &cells);
  return table_.empty() ? t : static_cast<float>(std::pow(t, 1.0 / config_.power));
}

size_t Cfar::firstDetection(const float* x, size_t n, size_t stride, size_t first, float min_value,
                            size_t end) const {
  std::vector<float> cells;
  for (size_t i = first, last = std::min(n, end); i < last; ++i) {
    const float v = x[i * stride];
    if (v >= min_value && lin(v) > thresholdAt(x, n, stride, i, nullptr, 1, &cells)) {
      return i;
    }
  }
  return n;
}

void Cfar::detect(const float* x, size_t n, size_t stride, std::vector<uint8_t>* hits,
                  size_t first) const {
  hits->assign(n, 0);
  const std::vector<double> prefix = runningSums(x, n, stride);
  std::vector<float> cells;
  for (size_t i = first; i < n; ++i) {
    (*hits)[i] = lin(x[i * stride]) > thresholdAt(x, n, stride, i, prefix.data(), 1, &cells);
  }
}

}  // namespace sonar
}  // namespace hull_modelling
