#pragma once

// offline_model's image footprints and coverage: the bag's camera images,
// one in every N and those a DefectReport names, placed on the model's own
// mesh along its own trajectory, through the same frames::FootprintPipeline
// and frames::CoverageMap as the image_footprints node.

#include <functional>
#include <optional>
#include <string>

#include <rosbag/bag.h>
#include <CLI/CLI.hpp>
#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/frames/coverage.h"
#include "hull_modelling/frames/footprints.h"

namespace hull_modelling {
namespace tools {

struct FootprintOfflineOptions {
  bool enabled = true;       ///< --footprints / --no-footprints
  std::string defect_topic;  ///< empty: /<robot>/defect_reports
  frames::FootprintConfig footprints;
  frames::CoverageConfig coverage;
};

/// What the footprints are placed with.
struct FootprintInputs {
  std::string out;    ///< the output folder
  std::string frame;  ///< the frame of the trajectory and the mesh ("hull")
  std::string image_topic, camera_info_topic;
  const common::Trajectory* trajectory = nullptr;  ///< base_link poses in `frame`
  const common::TriangleMesh* mesh = nullptr;      ///< the model, in `frame`
  /// base_link <- an image's frame, or nullopt.
  std::function<std::optional<Eigen::Isometry3d>(const std::string&)> extrinsic;
  bool quiet = false;
};

/// --footprints, --defect-topic and the footprints' and coverage's parameters.
void addFootprintOptions(CLI::App& app, FootprintOfflineOptions* options);

/// Writes OUT/footprints.json, OUT/footprints.csv, the kept images as
/// OUT/images/<stamp>.png, OUT/coverage.ply and OUT/coverage.json; prints the
/// counts and the covered share. Returns false (with a printed reason) when
/// there is nothing to place: no images, no camera_info, no mesh. Throws
/// std::runtime_error with a one-line reason on a write failure.
bool runFootprints(rosbag::Bag& bag, const FootprintOfflineOptions& options,
                   const FootprintInputs& inputs);

}  // namespace tools
}  // namespace hull_modelling
