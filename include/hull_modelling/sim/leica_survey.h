#pragma once

// A simulated Leica total-station survey of the structure: grid scans from one
// or more setups, and surveyed points that include the marker's corners, as an
// export that the leica module writes and reads (XML + SDB files).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/leica/export.h"
#include "hull_modelling/sim/ray_caster.h"

namespace hull_modelling {
namespace sim {

struct LeicaSurveyConfig {
  /// Instrument stations in `earth` (ground level); empty: stations chosen for
  /// the world (the far quay opposite the ship's starboard side, or around the
  /// tank outside its bund).
  std::vector<Eigen::Vector3d> stations;
  double instrument_height = 1.6;  ///< m above the station
  double angular_step = 0.001;     ///< rad between grid rows and columns (5 cm at 50 m)
  double max_range = 300.0;        ///< m
  double range_noise = 0.002;      ///< m, standard deviation
  double point_noise = 0.001;      ///< m, standard deviation of the surveyed points
  bool colour = true;              ///< the first scan has RGB (panorama camera)
  /// The local grid coordinates (east, north, height) of the `earth` origin: a
  /// total station works in large survey coordinates, kept in double precision.
  Eigen::Vector3d grid_origin = Eigen::Vector3d(2600000.0, 1200000.0, 400.0);
  double start_time = 1765000000.0;  ///< s since 1970 of the first scan
};

/// The default stations of a world (see LeicaSurveyConfig::stations).
std::vector<Eigen::Vector3d> defaultLeicaStations(const World& world);

/// Scans the world from each station over the angular box that holds the
/// structure. Scan points are relative to each setup's origin (east, north,
/// up); surveyed points are the marker corners ("marker_c0".."marker_c3", in
/// libapriltag's corner order) and the stations ("station_1", ...). The caster's
/// state is used as it is (the structure at rest for a quick survey).
leica::Export simulateLeicaSurvey(const RayCaster& caster, const LeicaSurveyConfig& config,
                                  uint32_t seed);

}  // namespace sim
}  // namespace hull_modelling
