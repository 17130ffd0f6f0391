#include "hull_modelling/sim/sonar.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

namespace hull_modelling {
namespace sim {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// splitmix64: small, fast and the same on every platform (unlike std:: distributions).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  /// Uniform in (0, 1].
  double uniform() { return static_cast<double>((next() >> 11) + 1) * 0x1.0p-53; }
  /// Exponential with mean 1: the intensity of a Rayleigh amplitude of unit power.
  float exponential() { return -std::log(static_cast<float>(uniform())); }

 private:
  uint64_t state_;
};

// Independent streams for the different random parts of a ping.
uint64_t streamSeed(uint32_t seed, uint64_t stream) {
  Rng mix((static_cast<uint64_t>(seed) << 32) ^ (stream * 0xd1b54a32d192ed03ULL));
  return mix.next();
}

void check(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("SonarConfig: bad ") + what);
}

bool isLittleEndian() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

}  // namespace

size_t dtypeSize(SonarDtype dtype) { return dtype == SonarDtype::kFloat32 ? 4 : 1; }

float acousticStrength(Material m) {
  switch (m) {
    case Material::kHull:
    case Material::kUnderwaterHull:
      return 1.0f;  // steel plate
    case Material::kDeck:
    case Material::kSuperstructure:
    case Material::kFunnel:
    case Material::kStair:
      return 0.9f;
    case Material::kAppendage:
    case Material::kPipe:
      return 1.1f;  // edges and curved steel: strong
    case Material::kMarker:
      return 0.8f;
    case Material::kQuay:
      return 0.8f;  // concrete
    case Material::kGround:
      return 0.3f;  // sediment
    case Material::kWater:
      return 0.0f;
  }
  return 0.5f;
}

void SonarConfig::validate() const {
  check(beam_count >= 1 && beam_count <= 4096, "beam_count (1-4096)");
  check(horizontal_fov > 0 && horizontal_fov < M_PI, "horizontal_fov (0-pi rad)");
  check(vertical_aperture > 0 && vertical_aperture < M_PI / 2, "vertical_aperture (0-pi/2 rad)");
  check(horizontal_beamwidth > 0, "horizontal_beamwidth (> 0)");
  check(range_min >= 0 && range_max > range_min, "range_min/range_max (0 <= min < max)");
  check(range_bins >= 1 && range_bins <= 100000, "range_bins (1-100000)");
  check(elevation_rays >= 1 && elevation_rays <= 1024, "elevation_rays (1-1024)");
  check(rate > 0, "rate (> 0)");
  check(frequency > 0, "frequency (> 0)");
  check(sound_speed > 0, "sound_speed (> 0)");
  check(absorption >= 0, "absorption (>= 0)");
  check(spreading_exponent >= 0, "spreading_exponent (>= 0)");
  check(gain >= 0, "gain (>= 0)");
  check(gamma > 0 && gamma <= 2, "gamma (0-2)");
  check(specular_strength >= 0 && specular_width > 0, "specular_strength/specular_width");
  check(surface_strength >= 0, "surface_strength (>= 0)");
  check(beam_overlap >= 0 && beam_overlap <= 1, "beam_overlap (0-1)");
  check(sidelobe_level >= 0, "sidelobe_level (>= 0)");
  check(range_resolution >= 0, "range_resolution (>= 0)");
  check(speckle >= 0 && speckle <= 1, "speckle (0-1)");
  check(noise_floor >= 0, "noise_floor (>= 0)");
  check(ringing_level >= 0 && ringing_length > 0, "ringing_level/ringing_length");
  check(multipath_probability >= 0 && multipath_probability <= 1, "multipath_probability (0-1)");
  check(multipath_strength >= 0 && surface_ghost_strength >= 0, "multipath strengths (>= 0)");
  check(spike_probability >= 0 && spike_probability <= 1, "spike_probability (0-1)");
  check(spike_strength >= 0, "spike_strength (>= 0)");
  check(dtype == SonarDtype::kUint8 || dtype == SonarDtype::kFloat32, "dtype");
}

float SonarPing::sample(size_t r, size_t b) const {
  const size_t i = r * beam_count + b;
  if (dtype == SonarDtype::kFloat32) {
    float v;
    std::memcpy(&v, &data[4 * i], 4);
    return v;
  }
  return data[i] / 255.f;
}

SonarSimulator::SonarSimulator(const RayCaster& caster, const SonarConfig& config)
    : caster_(caster), config_(config) {
  config_.validate();
  const int nb = config_.beam_count;
  const double half = 0.5 * config_.horizontal_fov;
  azimuths_.resize(nb, 0.0);
  for (int b = 0; b < nb && nb > 1; ++b) {
    const double f = -1.0 + 2.0 * b / (nb - 1);  // -1 .. 1
    azimuths_[b] = config_.beam_spacing == BeamSpacing::kUniformSine ? std::asin(f * std::sin(half))
                                                                     : f * half;
  }
  bin_width_ = (config_.range_max - config_.range_min) / config_.range_bins;
  ranges_.resize(config_.range_bins);
  for (int r = 0; r < config_.range_bins; ++r)
    ranges_[r] = config_.range_min + (r + 0.5) * bin_width_;

  // Elevation rays at the centres of equal slices of the aperture, weighted by a
  // Gaussian pattern that is -3 dB at the aperture's edges.
  const int ne = config_.elevation_rays;
  elevation_step_ = config_.vertical_aperture / ne;
  elevations_.resize(ne);
  elevation_weights_.resize(ne);
  double weight_sum = 0.0;
  for (int k = 0; k < ne; ++k) {
    elevations_[k] = -0.5 * config_.vertical_aperture + (k + 0.5) * elevation_step_;
    const double u = 2.0 * elevations_[k] / config_.vertical_aperture;
    elevation_weights_[k] = std::exp(-std::log(2.0) * u * u);
    weight_sum += elevation_weights_[k];
  }
  for (double& w : elevation_weights_) w /= weight_sum;

  // Overlap of the horizontal beam patterns (Gaussian, -3 dB at half the width).
  const double bw = config_.horizontal_beamwidth;
  auto pattern = [bw](double d) -> double {
    return std::exp(-4.0 * std::log(2.0) * d * d / (bw * bw));
  };
  overlap_taps_ = 0;
  if (config_.beam_overlap > 0 && nb > 1) {
    double min_step = std::numeric_limits<double>::infinity();
    for (int b = 1; b < nb; ++b) min_step = std::min(min_step, azimuths_[b] - azimuths_[b - 1]);
    while (overlap_taps_ < 16 && pattern((overlap_taps_ + 1) * min_step) > 0.01) ++overlap_taps_;
  }
  const int taps = 2 * overlap_taps_ + 1;
  overlap_.assign(static_cast<size_t>(nb) * taps, 0.0);
  for (int b = 0; b < nb; ++b) {
    double sum = 0.0;
    for (int j = -overlap_taps_; j <= overlap_taps_; ++j) {
      const int n = b + j;
      if (n < 0 || n >= nb) continue;
      const double w = j == 0 ? 1.0 : config_.beam_overlap * pattern(azimuths_[n] - azimuths_[b]);
      overlap_[b * taps + j + overlap_taps_] = w;
      sum += w;
    }
    for (int j = 0; j < taps; ++j) overlap_[b * taps + j] /= sum;
  }
}

// Adds an echo to the bins of one beam, conserving its energy: the slice of surface
// spans [r - spread/2, r + spread/2] and the pulse lasts one range resolution.
void SonarSimulator::deposit(std::vector<float>& column, double r, double spread,
                             double energy) const {
  const double resolution = config_.range_resolution > 0 ? config_.range_resolution : bin_width_;
  const double lo = r - 0.5 * spread, hi = r + 0.5 * spread + resolution;
  const int n = config_.range_bins;
  const double x0 = (lo - config_.range_min) / bin_width_;
  const double x1 = (hi - config_.range_min) / bin_width_;
  if (x1 <= 0 || x0 >= n) return;
  const int first = std::max(0, static_cast<int>(std::floor(x0)));
  const int last = std::min(n - 1, static_cast<int>(std::floor(x1)));
  const double scale = energy / (x1 - x0);
  for (int i = first; i <= last; ++i) {
    const double overlap = std::min(x1, i + 1.0) - std::max(x0, static_cast<double>(i));
    if (overlap > 0) column[i] += static_cast<float>(scale * overlap);
  }
}

SonarPing SonarSimulator::ping(const Eigen::Isometry3d& earth_T_sonar, uint32_t seed) const {
  const SonarConfig& c = config_;
  const int nb = c.beam_count, nr = c.range_bins, ne = c.elevation_rays;
  SonarPing out;
  out.beam_count = static_cast<uint32_t>(nb);
  out.dtype = c.dtype;
  out.is_bigendian = !isLittleEndian();
  out.frequency = static_cast<float>(c.frequency);
  out.sound_speed = static_cast<float>(c.sound_speed);
  out.tx_beamwidths = {static_cast<float>(c.vertical_aperture)};
  out.rx_beamwidths = {static_cast<float>(c.horizontal_beamwidth)};
  out.azimuths.resize(nb);
  out.beam_directions.resize(nb);
  for (int b = 0; b < nb; ++b) {
    out.azimuths[b] = static_cast<float>(azimuths_[b]);
    out.beam_directions[b] = Eigen::Vector3f(0.f, static_cast<float>(-std::sin(azimuths_[b])),
                                             static_cast<float>(std::cos(azimuths_[b])));
  }
  out.ranges.assign(ranges_.begin(), ranges_.end());
  out.true_range.assign(nb, kNaN);
  out.true_first_range.assign(nb, kNaN);
  out.true_point.assign(nb, Eigen::Vector3f::Constant(kNaN));

  const Eigen::Matrix3d rot = earth_T_sonar.linear();
  const Eigen::Vector3d origin = earth_T_sonar.translation();
  const double absorption = 0.2 * std::log(10.0) * c.absorption;  // two-way, nepers of intensity
  const double loss_min_range = std::max(c.range_min, 0.05);
  auto loss = [&](double r) -> double {
    const double rr = std::max(r, loss_min_range);
    return std::pow(rr, -c.spreading_exponent) * std::exp(-absorption * (r - 1.0));
  };
  const double spec_scale = 0.5 / (c.specular_width * c.specular_width);
  // Echo of the patch of surface a ray stands for: Lambert backscatter (cos^2) plus
  // a specular lobe, times the patch area, which grows as 1 / cos(incidence).
  auto backscatter = [&](double cos_inc) -> double {
    const double theta = std::acos(std::min(1.0, cos_inc));
    return cos_inc * (1.0 + c.specular_strength * std::exp(-spec_scale * theta * theta));
  };
  // Range extent of the slice of aperture a ray stands for: on a plane,
  // dr/de = r |n . du/de| / |n . u| (u the ray, n the normal), capped near grazing.
  auto spread = [&](double r, const Eigen::Vector3d& normal, const Eigen::Vector3d& dir_elev,
                    double cos_inc) -> double {
    const double slope = std::abs(normal.dot(dir_elev)) / std::max(cos_inc, 0.05);
    return r * elevation_step_ * std::min(slope, 20.0);
  };

  Rng path_rng(streamSeed(seed, 1));
  const bool multipath = path_rng.uniform() <= c.multipath_probability &&
                         (c.multipath_strength > 0 || c.surface_ghost_strength > 0);

  Rng jitter_rng(streamSeed(seed, 5));
  // Echo intensity before gain, beam-major while the rays are traced.
  std::vector<float> echo(static_cast<size_t>(nb) * nr, 0.f);
  std::vector<float> column(nr);
  for (int b = 0; b < nb; ++b) {
    std::fill(column.begin(), column.end(), 0.f);
    const double sa = std::sin(azimuths_[b]), ca = std::cos(azimuths_[b]);
    const Eigen::Vector3d dir0 = rot * Eigen::Vector3d(0.0, -sa, ca);
    const RayHit truth = caster_.cast(origin, dir0, 0.0, c.range_max, WaterMode::kStop);
    if (truth.hit && truth.material != Material::kWater && truth.distance >= c.range_min) {
      out.true_range[b] = static_cast<float>(truth.distance);
      out.true_point[b] = (out.beam_directions[b].cast<double>() * truth.distance).cast<float>();
    }
    double first = std::numeric_limits<double>::infinity();
    for (int k = 0; k < ne; ++k) {
      double e = elevations_[k];
      if (c.jitter_elevation) e += (jitter_rng.uniform() - 0.5) * elevation_step_;
      const double se = std::sin(e), ce = std::cos(e);
      const double weight = elevation_weights_[k];
      const Eigen::Vector3d dir = rot * Eigen::Vector3d(se, -sa * ce, ca * ce);
      const RayHit h = caster_.cast(origin, dir, 0.0, c.range_max, WaterMode::kStop);
      if (!h.hit) continue;
      const double r = h.distance;
      const double cos_inc = std::max(0.0, -h.normal.dot(dir));
      const bool water = h.material == Material::kWater;
      const double strength = water ? c.surface_strength : acousticStrength(h.material);
      const Eigen::Vector3d dir_elev = rot * Eigen::Vector3d(ce, sa * se, -ca * se);
      const double energy = weight * strength * backscatter(cos_inc);
      const double width = spread(r, h.normal, dir_elev, cos_inc);
      deposit(column, r, width, energy * loss(r));
      if (!water && r >= c.range_min) first = std::min(first, r);
      if (!water || !multipath) continue;
      // The surface echo bounces off the sonar side once more: a ghost at 2r.
      if (c.surface_ghost_strength > 0) {
        deposit(column, 2 * r, 2 * width, c.surface_ghost_strength * energy * loss(2 * r));
      }
      // Specular reflection at the surface, on to whatever lies beyond, and back.
      if (c.multipath_strength > 0 && r < c.range_max) {
        const Eigen::Vector3d flip(1.0, 1.0, -1.0);
        const Eigen::Vector3d dir2 = dir.cwiseProduct(flip);
        const RayHit h2 = caster_.cast(h.point, dir2, 1e-4, c.range_max - r, WaterMode::kStop);
        if (h2.hit && h2.material != Material::kWater) {
          const double r2 = r + h2.distance;
          const double cos2 = std::max(0.0, -h2.normal.dot(dir2));
          const double width2 = spread(r2, h2.normal, dir_elev.cwiseProduct(flip), cos2);
          deposit(column, r2, width2,
                  c.multipath_strength * weight * acousticStrength(h2.material) *
                      backscatter(cos2) * loss(r2));
        }
      }
    }
    if (std::isfinite(first)) out.true_first_range[b] = static_cast<float>(first);
    std::copy(column.begin(), column.end(), echo.begin() + static_cast<size_t>(b) * nr);
  }

  // Overlapping beam patterns, then far sidelobes; bin-major from here on.
  const int taps = 2 * overlap_taps_ + 1;
  std::vector<float> image(static_cast<size_t>(nr) * nb, 0.f);
  for (int b = 0; b < nb; ++b) {
    for (int j = -overlap_taps_; j <= overlap_taps_; ++j) {
      const double w = overlap_[b * taps + j + overlap_taps_];
      if (w == 0.0) continue;
      const float wf = static_cast<float>(w);
      const float* src = &echo[static_cast<size_t>(b + j) * nr];
      for (int r = 0; r < nr; ++r) image[static_cast<size_t>(r) * nb + b] += wf * src[r];
    }
  }
  const float gain2 = static_cast<float>(c.gain * c.gain);
  for (int r = 0; r < nr; ++r) {
    float* row = &image[static_cast<size_t>(r) * nb];
    double sum = 0.0;
    for (int b = 0; b < nb; ++b) sum += row[b];
    const float leak = static_cast<float>(c.sidelobe_level * sum);
    for (int b = 0; b < nb; ++b) row[b] = gain2 * (row[b] + leak);
  }

  // Random spikes (fish, debris, interference): one to three bins on one beam.
  Rng spike_rng(streamSeed(seed, 2));
  if (c.spike_probability > 0 && c.spike_strength > 0) {
    for (int b = 0; b < nb; ++b) {
      if (spike_rng.uniform() > c.spike_probability) continue;
      const int r0 = std::min(nr - 1, static_cast<int>(spike_rng.uniform() * nr));
      const int len = 1 + std::min(2, static_cast<int>(spike_rng.uniform() * 3));
      const double a = c.spike_strength * (0.5 + 0.5 * spike_rng.uniform());
      for (int r = r0; r < std::min(nr, r0 + len); ++r) {
        image[static_cast<size_t>(r) * nb + b] += static_cast<float>(a * a);
      }
    }
  }

  // Near-field ringing, the same along a row up to a small jitter per row.
  Rng ring_rng(streamSeed(seed, 3));
  if (c.ringing_level > 0) {
    for (int r = 0; r < nr; ++r) {
      const double x = (ranges_[r] - c.range_min) / c.ringing_length;
      if (x > 12) break;
      const double a = c.ringing_level * std::exp(-x) * (0.8 + 0.4 * ring_rng.uniform());
      const float i = static_cast<float>(a * a);
      float* row = &image[static_cast<size_t>(r) * nb];
      for (int b = 0; b < nb; ++b) row[b] += i;
    }
  }

  // Speckle on the echoes, Rayleigh noise, then the output samples.
  Rng pixel_rng(streamSeed(seed, 4));
  const float speckle = static_cast<float>(c.speckle);
  const float noise2 = static_cast<float>(c.noise_floor * c.noise_floor);
  const float half_gamma = static_cast<float>(0.5 * c.gamma);
  const size_t count = image.size();
  const size_t bytes = dtypeSize(c.dtype);
  out.data.resize(count * bytes);
  for (size_t i = 0; i < count; ++i) {
    float intensity = image[i];
    if (intensity > 0 && speckle > 0) {
      intensity *= (1.f - speckle) + speckle * pixel_rng.exponential();
    }
    if (noise2 > 0) intensity += noise2 * pixel_rng.exponential();
    const float amplitude = std::pow(intensity, half_gamma);
    if (c.dtype == SonarDtype::kFloat32) {
      std::memcpy(&out.data[4 * i], &amplitude, 4);
    } else {
      out.data[i] = static_cast<uint8_t>(std::lround(255.f * std::min(amplitude, 1.f)));
    }
  }
  return out;
}

}  // namespace sim
}  // namespace hull_modelling
