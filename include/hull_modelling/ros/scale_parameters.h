#pragma once

// The parameters of the sonar-camera scale (fusion::SonarCameraScaleConfig),
// declared once for the sonar_camera_scale node's private parameters
// (documented in config/sonar_camera_scale.yaml) and offline tools' options;
// the sonar detector's are sonar_mapper's (sonarParameters), the same names.

#include <string>
#include <vector>

#include "hull_modelling/fusion/sonar_camera_scale.h"
#include "hull_modelling/ros/core_parameter.h"

namespace hull_modelling {
namespace conversions {

/// The scale's own parameters, bound to the fields of `c`; `aperture_deg`
/// holds the vertical aperture in degrees (c->vertical_aperture is in radians).
inline std::vector<CoreParameter> scaleParameters(fusion::SonarCameraScaleConfig* c,
                                                  double* aperture_deg) {
  fusion::ScaleEstimatorConfig& e = c->estimator;
  return {
      {"window_seconds", &e.window_seconds, "s of ratios in the sliding window"},
      {"half_life", &e.half_life, "s over which a ratio's weight halves (0: all alike)"},
      {"max_ratios", &e.max_ratios, "ratios kept in the window, at most"},
      {"confidence", &e.confidence, "two-sided confidence of the outlier interval"},
      {"min_matches", &e.min_matches, "matches a ping needs to update the estimate"},
      {"min_inliers", &e.min_inliers, "inliers in the window for an estimate"},
      {"jump_fraction", &e.jump_fraction, "relative distance of a disagreeing batch"},
      {"jump_batches", &e.jump_batches, "disagreeing batches in a row that restart the window"},
      {"vertical_aperture_deg", aperture_deg, "deg, the sonar's elevation fan"},
      {"max_pixels", &c->max_pixels, "px from a beam's segment to its feature"},
      {"max_extrapolation", &c->max_extrapolation, "s a ping may lie past the last frame"},
  };
}

}  // namespace conversions
}  // namespace hull_modelling
