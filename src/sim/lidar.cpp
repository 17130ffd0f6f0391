#include "hull_modelling/sim/lidar.h"

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace hull_modelling {
namespace sim {

double lidarColumnAzimuth(const LidarConfig& c, int column) {
  return M_PI - 2.0 * M_PI * column / c.columns;
}

double lidarRowElevation(const LidarConfig& c, int row) {
  if (c.rows <= 1) return 0.0;
  return 0.5 * c.vertical_fov - c.vertical_fov * row / (c.rows - 1);
}

LidarSimulator::LidarSimulator(const RayCaster& caster, const LidarConfig& config)
    : caster_(caster), config_(config) {
  if (config.rows < 1 || config.columns < 1 || !(config.rate > 0) ||
      !(config.range_max > config.range_min) || config.range_min < 0) {
    throw std::invalid_argument(
        "LiDAR configuration: rows, columns and rate must be positive "
        "and 0 <= range_min < range_max");
  }
}

common::PointCloud LidarSimulator::sweep(double start, const PoseFunction& earth_T_sensor,
                                         uint32_t seed) const {
  const LidarConfig& c = config_;
  const int rows = c.rows, cols = c.columns;
  const size_t n = static_cast<size_t>(rows) * cols;
  common::PointCloud cloud;
  cloud.stamp = start;
  cloud.width = static_cast<uint32_t>(cols);
  cloud.height = static_cast<uint32_t>(rows);
  cloud.points.assign(n, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  cloud.intensity.assign(n, 0.f);
  cloud.time.assign(n, 0.0);
  cloud.reflectivity.assign(n, 0);
  cloud.ring.assign(n, 0);
  cloud.ambient.assign(n, 0);
  cloud.range_mm.assign(n, 0);

  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double period = 1.0 / c.rate;
  const double cos_max_incidence = std::cos(c.max_incidence);

  std::vector<double> cos_el(rows), sin_el(rows);
  for (int r = 0; r < rows; ++r) {
    const double el = lidarRowElevation(c, r);
    cos_el[r] = std::cos(el);
    sin_el[r] = std::sin(el);
  }
  for (int col = 0; col < cols; ++col) {
    const double dt = period * col / cols;
    const double t_ns = std::round(dt * 1e9) * 1e-9;
    const Eigen::Isometry3d pose = earth_T_sensor(start + dt);
    const Eigen::Matrix3d rot = pose.linear();
    const Eigen::Vector3d origin = pose.translation();
    const double az = lidarColumnAzimuth(c, col);
    const double ca = std::cos(az), sa = std::sin(az);
    for (int r = 0; r < rows; ++r) {
      const size_t i = static_cast<size_t>(r) * cols + col;
      cloud.ring[i] = static_cast<uint16_t>(r);
      cloud.time[i] = t_ns;
      const Eigen::Vector3d d_sensor(cos_el[r] * ca, cos_el[r] * sa, sin_el[r]);
      // Draw every random number for every pixel so a change of scene never
      // shifts the noise of other pixels.
      const double noise = gauss(rng);
      const double drop = u01(rng);
      const double refl_noise = gauss(rng);
      const double ambient_noise = u01(rng);
      const RayHit hit =
          caster_.cast(origin, rot * d_sensor, c.range_min, c.range_max, WaterMode::kStop);
      cloud.ambient[i] = static_cast<uint16_t>(20 + 30 * ambient_noise);
      if (!hit.hit || hit.material == Material::kWater) continue;
      const double cos_inc = -hit.normal.dot(rot * d_sensor);
      if (cos_inc < cos_max_incidence || drop < c.dropout) continue;
      const double reflectivity = materialReflectivity(hit.material);
      const double signal = reflectivity * cos_inc / std::max(1.0, hit.distance * hit.distance);
      if (signal < c.min_signal) continue;
      const double sigma = c.range_noise + c.range_noise_per_m * hit.distance;
      const double range = hit.distance + sigma * noise;
      if (range < c.range_min || range > c.range_max) continue;
      cloud.points[i] = (range * d_sensor).cast<float>();
      cloud.range_mm[i] = static_cast<uint32_t>(std::lround(range * 1000.0));
      cloud.intensity[i] = static_cast<float>(3000.0 * signal);
      const double refl = std::clamp(255.0 * reflectivity * (1.0 + 0.05 * refl_noise), 1.0, 255.0);
      cloud.reflectivity[i] = static_cast<uint16_t>(refl);
      cloud.ambient[i] = static_cast<uint16_t>(cloud.ambient[i] + 200 * reflectivity);
    }
  }
  return cloud;
}

}  // namespace sim
}  // namespace hull_modelling
