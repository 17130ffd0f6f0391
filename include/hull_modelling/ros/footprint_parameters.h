#pragma once

// The parameters of the image footprints and the inspection coverage
// (frames::FootprintConfig, frames::CoverageConfig), declared once for the
// image_footprints node's private parameters (snake_case) and offline_model's
// options (the same names in kebab-case). Defaults are the configs' own values.

#include <vector>

#include "hull_modelling/frames/coverage.h"
#include "hull_modelling/frames/footprints.h"
#include "hull_modelling/ros/core_parameter.h"

namespace hull_modelling {
namespace conversions {

/// The selection's and the footprints' parameters, bound to the fields of `c`.
inline std::vector<CoreParameter> footprintParameters(frames::FootprintConfig* c) {
  return {
      {"select_every", &c->select_every, "keep one image in every N (1: all)"},
      {"report_window", &c->report_window,
       "s; an image not kept waits this long for a defect report, and a report for its image"},
      {"stamp_tolerance", &c->stamp_tolerance, "s; a report names the image stamped within it"},
      {"footprint_max_range", &c->max_range, "m; a centre ray meets the hull within it"},
      {"lidar_axis_angle", &c->lidar_axis_angle,
       "rad; LiDAR points this near the optical axis give the depth without a mesh"},
      {"lidar_min_points", &c->lidar_min_points, "LiDAR points near the axis a depth needs"},
      {"lidar_inlier_distance", &c->lidar_inlier_distance,
       "m; LiDAR points this near the plane fitted round the axis are its inliers"},
      {"lidar_inlier_distance_per_m", &c->lidar_inlier_distance_per_m,
       "m per m of range added to lidar_inlier_distance"},
  };
}

/// The coverage's parameters, bound to the fields of `c`.
inline std::vector<CoreParameter> coverageParameters(frames::CoverageConfig* c) {
  return {
      {"coverage_max_distance", &c->max_distance, "m from the camera a triangle is seen within"},
      {"coverage_max_incidence", &c->max_incidence,
       "rad between the view ray and the surface normal, at most"},
      {"required_resolution", &c->required_resolution,
       "mm per pixel the covered share at the required resolution asks for"},
      {"coverage_samples", &c->samples, "points tested per triangle: 1 or 4"},
      {"coverage_two_sided", &c->two_sided, "count triangles seen from behind too"},
      {"coverage_threads", &c->threads, "threads (0: one per core)"},
  };
}

}  // namespace conversions
}  // namespace hull_modelling
