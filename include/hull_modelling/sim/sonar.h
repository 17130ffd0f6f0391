#pragma once

// Simulated forward-looking multibeam imaging sonar (an Oculus-like fan of beams).
//
// Sonar frame, as in ProjectedSonarImage: z forward, x up, y = z cross x (to the
// right). A beam at azimuth a and elevation e points along
// (sin e, -sin a cos e, cos a cos e): positive azimuth is to the left, positive
// elevation up.

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"

namespace hull_modelling {
namespace sim {

/// How the beam azimuths are spread over the field of view.
enum class BeamSpacing {
  kUniformSine,   ///< equal steps in sin(azimuth), like the Oculus bearing table
  kUniformAngle,  ///< equal steps in azimuth
};

/// Sample types of the image; the values are the SonarImageData DTYPE_* constants.
enum class SonarDtype : uint32_t {
  kUint8 = 0,    ///< DTYPE_UINT8: round(255 * clamp(amplitude^gamma, 0, 1))
  kFloat32 = 8,  ///< DTYPE_FLOAT32: amplitude^gamma (1 is full scale), not clamped
};

/// Size in bytes of one sample.
size_t dtypeSize(SonarDtype dtype);

/// Acoustic backscatter strength of a material at normal incidence (steel 1).
/// Material::kWater gives 0: the surface return is SonarConfig::surface_strength.
float acousticStrength(Material m);

/// Parameters of the simulated sonar. Amplitudes are linear, in full-scale units
/// (1 is the largest 8-bit value), before the display gamma; intensities are
/// amplitudes squared.
struct SonarConfig {
  // Geometry.
  int beam_count = 256;                          ///< beams in the fan (256; 128-512 usual)
  double horizontal_fov = 130.0 * M_PI / 180.0;  ///< rad, 130 deg (60 deg also common)
  BeamSpacing beam_spacing = BeamSpacing::kUniformSine;
  double vertical_aperture = 20.0 * M_PI / 180.0;    ///< rad, -3 dB width across elevation
  double horizontal_beamwidth = 1.0 * M_PI / 180.0;  ///< rad, -3 dB width of one beam
  double range_min = 0.1;                            ///< m, near edge of the first bin
  double range_max = 10.0;                           ///< m, far edge of the last bin
  int range_bins = 500;                              ///< bins between them (500-1000)
  int elevation_rays = 16;  ///< rays cast per beam across the vertical aperture
  /// Cast each ray at a random elevation within its slice (stratified sampling),
  /// which turns the steps between slices into noise; false: at the slice centres.
  bool jitter_elevation = true;

  // Acoustics (rate, frequency and sound speed are only reported).
  double rate = 10.0;               ///< pings per second (5-15 Hz); the caller schedules pings
  double frequency = 750e3;         ///< Hz, centre frequency (PingInfo.frequency)
  double sound_speed = 1500.0;      ///< m/s (PingInfo.sound_speed)
  double absorption = 0.2;          ///< dB/m one way (about 0.2 at 750 kHz, 0.5 at 1.2 MHz)
  double spreading_exponent = 0.5;  ///< intensity ~ r^-n (1 at 1 m), net of the sonar's TVG

  // Echo formation.
  double gain = 2.0;               ///< amplitude gain applied to the echoes (not the noise)
  double gamma = 0.6;              ///< samples are amplitude^gamma (the Oculus applies about 0.5)
  double specular_strength = 1.5;  ///< extra backscatter at normal incidence, times Lambert
  double specular_width = 6.0 * M_PI / 180.0;  ///< rad, width of that lobe
  double surface_strength = 0.25;              ///< backscatter of the water surface seen from below
  /// Fraction of a beam's neighbours' echo it also receives, from the overlap of
  /// the horizontal beam patterns (Gaussian of horizontal_beamwidth); 0 disables.
  double beam_overlap = 1.0;
  /// Far sidelobes: each beam also receives this fraction of the echo intensity of
  /// every beam at the same range (arcs across the fan at bright targets).
  double sidelobe_level = 2e-5;
  /// Range resolution (pulse length c*tau/2) in m; 0 means one bin.
  double range_resolution = 0.0;

  // Noise and artefacts.
  double speckle = 1.0;          ///< 0: none, 1: fully developed (Rayleigh amplitude) speckle
  double noise_floor = 0.01;     ///< RMS amplitude of the (Rayleigh) noise: mean 14 of 255
  double ringing_level = 0.1;    ///< amplitude of the near-field ringing at range_min
  double ringing_length = 0.06;  ///< m, e-folding length of the ringing beyond range_min
  /// Probability per ping of multipath: each ray that ends at the water surface
  /// is reflected there and its echo arrives at the total path length; the
  /// surface echo itself reappears at twice its range.
  double multipath_probability = 0.5;
  double multipath_strength = 0.3;      ///< intensity factor of the surface-reflected paths
  double surface_ghost_strength = 0.3;  ///< intensity factor of the surface echo at 2r
  double spike_probability = 0.02;      ///< probability per beam and ping of a random spike
  double spike_strength = 0.8;          ///< peak amplitude of a spike

  SonarDtype dtype = SonarDtype::kUint8;

  /// Throws std::invalid_argument naming the first bad parameter.
  void validate() const;
};

/// One simulated ping: the fields of ProjectedSonarImage plus the ground truth.
struct SonarPing {
  std::vector<float> azimuths;  ///< rad, one per beam, increasing (beam 0 is -fov/2)
  /// Unit beam vectors in the sonar frame: (0, -sin a, cos a).
  std::vector<Eigen::Vector3f> beam_directions;
  std::vector<float> ranges;  ///< m, centre of each range bin
  uint32_t beam_count = 0;
  SonarDtype dtype = SonarDtype::kUint8;
  bool is_bigendian = false;
  /// ranges.size() * beam_count samples; bin r, beam b at index r * beam_count + b.
  std::vector<uint8_t> data;
  float frequency = 0.f;             ///< Hz
  float sound_speed = 0.f;           ///< m/s
  std::vector<float> tx_beamwidths;  ///< one element: the vertical aperture, rad
  std::vector<float> rx_beamwidths;  ///< one element: the horizontal beam width, rad

  // Ground truth, one element per beam.
  /// Range of the first solid surface along the zero-elevation ray, NaN when there
  /// is none in [range_min, range_max] (or the ray ends at the water surface first).
  std::vector<float> true_range;
  /// The hit point of that ray in the sonar frame, NaN when none.
  std::vector<Eigen::Vector3f> true_point;
  /// The closest solid return over the elevation rays cast for this ping (the
  /// leading edge of the echo), NaN when none in the window.
  std::vector<float> true_first_range;

  size_t rangeCount() const { return ranges.size(); }
  /// The sample of bin r and beam b as a float (8-bit samples divided by 255).
  float sample(size_t r, size_t b) const;
};

/// Renders sonar pings of the world that a RayCaster holds, at its current state
/// (structure pose and water level). Thread-safe: ping() is const.
class SonarSimulator {
 public:
  /// Throws std::invalid_argument for a bad config. The caster must outlive this.
  SonarSimulator(const RayCaster& caster, const SonarConfig& config = SonarConfig());

  /// A ping from a sonar at earth_T_sonar (sonar frame as above). The same pose,
  /// caster state and seed give the same bytes.
  SonarPing ping(const Eigen::Isometry3d& earth_T_sonar, uint32_t seed) const;

  const SonarConfig& config() const { return config_; }
  const std::vector<double>& azimuths() const { return azimuths_; }
  const std::vector<double>& rangeCentres() const { return ranges_; }

 private:
  void deposit(std::vector<float>& column, double r, double spread, double energy) const;

  const RayCaster& caster_;
  SonarConfig config_;
  std::vector<double> azimuths_;
  std::vector<double> ranges_;
  std::vector<double> elevations_;         ///< centres of the elevation slices, rad
  std::vector<double> elevation_weights_;  ///< beam pattern at those, summing to 1
  int overlap_taps_ = 0;                   ///< K: the overlap kernel spans beams b-K..b+K
  std::vector<double> overlap_;            ///< beam b, tap j in -K..K at index b * (2K+1) + j + K
  double bin_width_ = 0.0;
  double elevation_step_ = 0.0;
};

}  // namespace sim
}  // namespace hull_modelling
