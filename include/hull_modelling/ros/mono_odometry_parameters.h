#pragma once

// The parameters of the monocular visual odometry (fusion::MonoOdometryConfig),
// declared once for the mono_odometry node's private parameters (documented in
// config/mono_odometry.yaml) and offline tools' options.

#include <vector>

#include "hull_modelling/fusion/mono_odometry.h"
#include "hull_modelling/ros/core_parameter.h"

namespace hull_modelling {
namespace conversions {

/// The odometry's parameters, bound to the fields of `c`.
inline std::vector<CoreParameter> monoOdometryParameters(fusion::MonoOdometryConfig* c) {
  return {
      {"features", &c->features, "ORB features per image"},
      {"scale_factor", &c->scale_factor, "of the ORB pyramid"},
      {"levels", &c->levels, "of the ORB pyramid"},
      {"clahe", &c->clahe, "contrast enhancement first (underwater images)"},
      {"clahe_clip", &c->clahe_clip, "CLAHE clip limit"},
      {"clahe_tiles", &c->clahe_tiles, "CLAHE tiles across the image (and down)"},
      {"max_hamming", &c->max_hamming, "largest descriptor distance of a match"},
      {"ratio", &c->ratio, "best over second-best descriptor distance, at most"},
      {"search_radius", &c->search_radius, "px around a map point's predicted pixel"},
      {"init_min_parallax", &c->init_min_parallax, "px, median displacement to initialise"},
      {"init_min_angle", &c->init_min_angle, "deg, median triangulation angle to initialise"},
      {"init_min_points", &c->init_min_points, "triangulated points to initialise"},
      {"reprojection_px", &c->reprojection_px, "px, inlier threshold"},
      {"min_tracked", &c->min_tracked, "PnP inliers for a pose"},
      {"lost_frames", &c->lost_frames, "failed frames in a row that start a new map"},
      {"keyframe_ratio", &c->keyframe_ratio, "a keyframe below this share of the last's points"},
      {"keyframe_max_gap", &c->keyframe_max_gap, "frames, at most, between keyframes"},
      {"min_point_angle", &c->min_point_angle, "deg, triangulation angle of a new point"},
      {"window", &c->window, "keyframes in the local bundle adjustment"},
      {"ba_iterations", &c->ba_iterations, "iterations of the local bundle adjustment"},
      {"max_keyframes", &c->max_keyframes, "keyframes kept for the local map"},
  };
}

}  // namespace conversions
}  // namespace hull_modelling
