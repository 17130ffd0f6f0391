#pragma once

// The parameters of the image_footprints node (documented in
// config/image_footprints.yaml): the footprints' and the coverage's from
// conversions::footprintParameters and coverageParameters (offline_model's
// options too), and the node's own.

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <ros/node_handle.h>

#include "hull_modelling/ros/footprint_parameters.h"

namespace hull_modelling {
namespace nodes {

struct ImageFootprintsNodeConfig {
  frames::FootprintConfig footprints;
  frames::CoverageConfig coverage;
  std::string world_frame = "hull";  ///< of the footprints, the mesh and the markers
  std::string mesh_file;             ///< PLY in world_frame; empty: the `mesh` topic
  double tf_timeout = 0.1;           ///< s to wait for the pose at an image's or sweep's stamp
  double max_sweep_age = 0.5;        ///< s between an image and the sweep it takes its depth from
  double coverage_period = 2.0;      ///< s (wall), at most one coverage per period
  double marker_size = 0.3;          ///< m, diameter of the spheres, height of the text
  std::string save_directory;        ///< ~save's folder when the request names none
  double diagnostic_period = 1.0;    ///< s (wall) between /diagnostics messages
  double warning_period = 5.0;       ///< s between repeats of a throttled warning
};

/// Reads the parameters; throws std::invalid_argument naming the first that
/// cannot work.
inline ImageFootprintsNodeConfig readImageFootprintsConfig(const ros::NodeHandle& nh) {
  ImageFootprintsNodeConfig c;
  for (const auto& [name, field] :
       std::vector<std::pair<std::string, double*>>{{"tf_timeout", &c.tf_timeout},
                                                    {"max_sweep_age", &c.max_sweep_age},
                                                    {"coverage_period", &c.coverage_period},
                                                    {"marker_size", &c.marker_size},
                                                    {"diagnostic_period", &c.diagnostic_period},
                                                    {"warning_period", &c.warning_period}}) {
    nh.param(name, *field, *field);
    if (!(*field > 0)) throw std::invalid_argument(name + " must be positive");
  }
  nh.param("world_frame", c.world_frame, c.world_frame);
  nh.param("mesh_file", c.mesh_file, c.mesh_file);
  nh.param("save_directory", c.save_directory, c.save_directory);
  conversions::readParameters(nh, conversions::footprintParameters(&c.footprints));
  conversions::readParameters(nh, conversions::coverageParameters(&c.coverage));
  for (const std::string& e : {c.footprints.check(), c.coverage.check()}) {
    if (!e.empty()) throw std::invalid_argument(e);
  }
  if (c.world_frame.empty()) throw std::invalid_argument("world_frame must be set");
  return c;
}

}  // namespace nodes
}  // namespace hull_modelling
