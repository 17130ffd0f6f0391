#pragma once

// offline_model --pipeline sonar: the inspection map of an AUV bag, in message
// order, through the same SonarMapper as the sonar_mapper node.

#include <map>
#include <memory>
#include <string>

#include <rosbag/bag.h>
#include <tf2/buffer_core.h>
#include <CLI/CLI.hpp>

#include "hull_modelling/sonar/sonar_mapper.h"

namespace hull_modelling {
namespace tools {

struct SonarOfflineOptions {
  std::string bag, out;
  std::string topic;        ///< empty: the bag's only ProjectedSonarImage topic
  std::string world_frame;  ///< empty: the root of the sonar frame's tf tree
  std::string poses;        ///< TUM base_link poses instead of the bag's /tf
  /// With poses: the frame they are of (default: <prefix of the sonar frame>/base_link).
  std::string base_frame;
  bool quiet = false;
  std::string cfar = "so";  ///< ca, so, go or os
  sonar::SonarMapperConfig mapper;
};

/// The sonar topic: `given`, or the bag's only ProjectedSonarImage topic.
/// Throws std::runtime_error when there is none or several.
std::string sonarTopic(rosbag::Bag& bag, const std::string& given);

/// Every transform of the bag's /tf and /tf_static, kept for its whole length;
/// `parent`, when given, gets each child frame's parent.
std::unique_ptr<tf2::BufferCore> bagTransforms(rosbag::Bag& bag,
                                               std::map<std::string, std::string>* parent);

/// The sonar options (--sonar-topic, --world-frame, the detector's and the map's).
void addSonarOptions(CLI::App& app, SonarOfflineOptions* options);

/// Builds OUT/inspection_map.bt, OUT/sonar_cloud.ply and OUT/sonar_summary.json;
/// prints a summary. Throws std::runtime_error with a one-line reason.
int runSonar(const SonarOfflineOptions& options);

}  // namespace tools
}  // namespace hull_modelling
