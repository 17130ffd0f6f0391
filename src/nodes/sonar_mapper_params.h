#pragma once

// The parameters of the sonar_mapper node (documented in config/sonar_mapper.yaml):
// the detector's and the map's from conversions::sonarParameters (offline_model's
// options too), and the node's own.

#include <stdexcept>
#include <string>
#include <variant>

#include <ros/node_handle.h>

#include "hull_modelling/ros/sonar_conversions.h"
#include "hull_modelling/ros/sonar_parameters.h"
#include "hull_modelling/sonar/sonar_mapper.h"

namespace hull_modelling {
namespace nodes {

struct SonarMapperNodeConfig {
  sonar::SonarMapperConfig mapper;
  std::string cfar = sonar::cfarKindName(sonar::DetectorConfig().cfar.kind);
  /// The map's frame: `hull` (marker-anchored, moves with the vessel) so that
  /// tides and waves do not smear the map and it lines up with the other maps.
  std::string world_frame = "hull";
  std::string odom_frame;           ///< default "<robot>/odom"
  bool odom_fallback = true;        ///< map in odom_frame until world_frame exists on tf
  double tf_timeout = 0.1;          ///< s to wait for the pose at a ping's stamp
  double publish_rate = 2.0;        ///< Hz, at most, of the map outputs
  std::string colour_by = "depth";  ///< depth | hits
  conversions::VoxelColour colour = conversions::VoxelColour::kDepth;
  double diagnostic_period = 1.0;  ///< s (wall) between /diagnostics messages
  double stale_timeout = 2.0;      ///< s (wall) without a ping: the input is stale
  std::string save_directory;      ///< ~save_map's directory when the request gives none
  double warning_period = 5.0;     ///< s between repeats of a throttled warning
};

/// Reads the parameters; throws std::invalid_argument naming the first of the
/// node's own that cannot work (the core's are checked by sonar::SonarMapper).
inline SonarMapperNodeConfig readSonarMapperConfig(const ros::NodeHandle& nh) {
  SonarMapperNodeConfig c;
  std::string robot = "auv";
  nh.param("robot", robot, robot);
  nh.param("world_frame", c.world_frame, c.world_frame);
  nh.param("odom_frame", c.odom_frame, robot + "/odom");
  nh.param("odom_fallback", c.odom_fallback, c.odom_fallback);
  nh.param("tf_timeout", c.tf_timeout, c.tf_timeout);
  nh.param("publish_rate", c.publish_rate, c.publish_rate);
  nh.param("colour_by", c.colour_by, c.colour_by);
  nh.param("diagnostic_period", c.diagnostic_period, c.diagnostic_period);
  nh.param("stale_timeout", c.stale_timeout, c.stale_timeout);
  nh.param("save_directory", c.save_directory, c.save_directory);
  nh.param("warning_period", c.warning_period, c.warning_period);
  conversions::readParameters(nh, conversions::sonarParameters(&c.mapper, &c.cfar));
  c.mapper.detector.cfar.kind = sonar::parseCfarKind(c.cfar);
  c.colour = conversions::parseVoxelColour(c.colour_by);
  if (c.world_frame.empty()) throw std::invalid_argument("world_frame must be set");
  if (!(c.tf_timeout >= 0) || !(c.publish_rate > 0) || !(c.diagnostic_period > 0) ||
      !(c.stale_timeout > 0)) {
    throw std::invalid_argument(
        "need tf_timeout >= 0 and publish_rate, diagnostic_period, stale_timeout > 0");
  }
  return c;
}

}  // namespace nodes
}  // namespace hull_modelling
