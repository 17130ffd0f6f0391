#pragma once

// The parameters of the sonar pipeline (sonar::SonarMapperConfig), declared once
// for the sonar_mapper node's private parameters (snake_case, documented in
// config/sonar_mapper.yaml) and offline_model's --pipeline sonar options (the
// same names in kebab-case). Defaults are the config's own values.

#include <string>
#include <variant>
#include <vector>

#include "hull_modelling/ros/core_parameter.h"
#include "hull_modelling/sonar/sonar_mapper.h"

namespace hull_modelling {
namespace conversions {

using SonarParameter = CoreParameter;

/// The detector's and the map's parameters, bound to the fields of `config`;
/// `cfar` holds the CFAR variant's name (ca, so, go, os: sonar::parseCfarKind).
inline std::vector<SonarParameter> sonarParameters(sonar::SonarMapperConfig* config,
                                                   std::string* cfar) {
  sonar::DetectorConfig& d = config->detector;
  sonar::InspectionMapConfig& m = config->map;
  return {
      {"speckle_range_bins", &d.speckle_range_bins, "median filter: range bins (odd)"},
      {"speckle_beams", &d.speckle_beams, "median filter: beams (odd)"},
      {"cfar", cfar, "CFAR variant: ca, so, go or os"},
      {"cfar_pfa", &d.cfar.false_alarm_rate, "CFAR false-alarm rate"},
      {"cfar_training_length", &d.cfar_training_length,
       "m, all training cells (0: cfar_training_cells)"},
      {"cfar_guard_length", &d.cfar_guard_length, "m, all guard cells (0: cfar_guard_cells)"},
      {"sample_gamma", &d.sample_gamma,
       "the samples are echo amplitudes to this power (display gamma; 1: linear)"},
      {"cfar_training_cells", &d.cfar.training_cells, "with a training length of 0"},
      {"cfar_guard_cells", &d.cfar.guard_cells, "with a guard length of 0"},
      {"cfar_os_rank", &d.cfar.os_rank, "os: the order statistic, a fraction of the cells"},
      {"min_intensity", &d.min_intensity, "8-bit scale; weaker detections are dropped"},
      {"sonar_min_range", &d.min_range, "m; nearer bins are not searched"},
      {"window_beams", &d.window_beams, "outlier window across beams (odd; 1: off)"},
      {"window_tolerance", &d.window_tolerance, "m from the window's median range"},
      {"window_min_returns", &d.window_min_returns, "returns a window needs"},
      {"vertical_offset", &d.vertical_offset, "m along the sonar's x (up)"},
      {"map_resolution", &m.resolution, "m, voxel edge of the inspection map"},
      {"map_min_points", &m.min_points, "points a voxel needs (0: from the resolution)"},
      {"cloud_resolution", &m.cloud_resolution, "m, cell of the dense cloud's filter"},
  };
}

}  // namespace conversions
}  // namespace hull_modelling
