#pragma once

#include <vector>

#include <visualization_msgs/Marker.h>

#include <hull_modelling/ProjectedSonarImage.h>

#include "hull_modelling/sonar/inspection_map.h"
#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace conversions {

/// The ping of a ProjectedSonarImage (stamp, frame, beam directions, range
/// table and samples as given); sonar::validatePing checks it.
sonar::Ping pingFromMsg(const hull_modelling::ProjectedSonarImage& msg);

/// What colours the voxels of the inspection map's marker: their height (z) or
/// their hits, each over its range among the voxels, along the turbo colour map.
enum class VoxelColour { kDepth, kHits };
/// "depth" or "hits"; throws std::invalid_argument for other names.
VoxelColour parseVoxelColour(const std::string& name);

/// The occupied voxels as one CUBE_LIST marker (ns "sonar_voxels", id 0) of
/// cubes `resolution` wide, one colour per cube; a DELETE of it when there is
/// none. The header is the caller's.
visualization_msgs::Marker toMarker(const std::vector<sonar::OccupiedVoxel>& voxels,
                                    double resolution, VoxelColour colour);

}  // namespace conversions
}  // namespace hull_modelling
