#pragma once

// A simulated spinning LiDAR in the manner of the Ouster OS1: organized sweeps
// (row = beam, column = azimuth step), per-point time within the sweep, and each
// point measured from the pose the sensor had at its own firing time, so the
// motion during the sweep is in the data exactly as a real sensor records it.

#include <cstdint>
#include <functional>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/sim/ray_caster.h"

namespace hull_modelling {
namespace sim {

struct LidarConfig {
  int rows = 64;                    ///< beams; row 0 is the top beam
  int columns = 1024;               ///< 512, 1024 or 2048 per revolution
  double rate = 10.0;               ///< revolutions per second (10 or 20)
  double vertical_fov = 0.785398;   ///< rad, beams evenly spread over +/- half of it (45 deg)
  double range_min = 0.3;           ///< m
  double range_max = 100.0;         ///< m
  double range_noise = 0.01;        ///< standard deviation at 0 m, m
  double range_noise_per_m = 2e-4;  ///< added standard deviation per metre of range
  double dropout = 0.01;            ///< probability that a return is lost
  double max_incidence = 1.45;      ///< rad from the normal; flatter returns are lost
  double min_signal =
      2e-5;  ///< reflectivity * cos(incidence) / r^2 below it is lost (10 % at 70 m)
};

/// Azimuth of a column (rad, in the sensor frame): column 0 faces -x and the
/// azimuth decreases with the column index, as in a destaggered ouster-ros cloud.
double lidarColumnAzimuth(const LidarConfig& config, int column);
/// Elevation of a row (rad): +fov/2 for row 0 down to -fov/2 for the last row.
double lidarRowElevation(const LidarConfig& config, int row);

class LidarSimulator {
 public:
  /// earth_T_sensor(t) is asked once per column, t in seconds (absolute).
  using PoseFunction = std::function<Eigen::Isometry3d(double)>;

  LidarSimulator(const RayCaster& caster, const LidarConfig& config);

  /// One sweep starting at `start` (its stamp): rows x columns points in the
  /// ouster-ros attributes (intensity, time, reflectivity, ring, ambient, range).
  /// Lost returns are NaN points with range 0. The ray caster's state (structure
  /// pose, water level) must be set for this sweep before the call.
  common::PointCloud sweep(double start, const PoseFunction& earth_T_sensor, uint32_t seed) const;

  const LidarConfig& config() const { return config_; }

 private:
  const RayCaster& caster_;
  LidarConfig config_;
};

}  // namespace sim
}  // namespace hull_modelling
