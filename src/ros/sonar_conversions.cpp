#include "hull_modelling/ros/sonar_conversions.h"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "hull_modelling/mesh/colour.h"

namespace hull_modelling {
namespace conversions {

sonar::Ping pingFromMsg(const hull_modelling::ProjectedSonarImage& msg) {
  sonar::Ping p;
  p.stamp = msg.header.stamp.toSec();
  p.frame_id = msg.header.frame_id;
  p.beam_directions.reserve(msg.beam_directions.size());
  for (const geometry_msgs::Vector3& d : msg.beam_directions) {
    p.beam_directions.emplace_back(static_cast<float>(d.x), static_cast<float>(d.y),
                                   static_cast<float>(d.z));
  }
  p.ranges = msg.ranges;
  p.beam_count = msg.image.beam_count;
  p.dtype = msg.image.dtype;
  p.is_bigendian = msg.image.is_bigendian;
  p.data = msg.image.data;
  return p;
}

VoxelColour parseVoxelColour(const std::string& name) {
  if (name == "depth") return VoxelColour::kDepth;
  if (name == "hits") return VoxelColour::kHits;
  throw std::invalid_argument("the voxel colour must be depth or hits, not '" + name + "'");
}

visualization_msgs::Marker toMarker(const std::vector<sonar::OccupiedVoxel>& voxels,
                                    double resolution, VoxelColour colour) {
  visualization_msgs::Marker m;
  m.ns = "sonar_voxels";
  m.id = 0;
  m.type = visualization_msgs::Marker::CUBE_LIST;
  m.action = voxels.empty() ? visualization_msgs::Marker::DELETE : visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = resolution;
  const auto value = [colour](const sonar::OccupiedVoxel& v) {
    return colour == VoxelColour::kDepth ? static_cast<double>(v.centre.z())
                                         : static_cast<double>(v.hits);
  };
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const sonar::OccupiedVoxel& v : voxels) {
    lo = std::min(lo, value(v));
    hi = std::max(hi, value(v));
  }
  m.points.reserve(voxels.size());
  m.colors.reserve(voxels.size());
  for (const sonar::OccupiedVoxel& v : voxels) {
    geometry_msgs::Point p;
    p.x = v.centre.x();
    p.y = v.centre.y();
    p.z = v.centre.z();
    m.points.push_back(p);
    const common::Rgb rgb =
        mesh::colourMap(mesh::ColourMap::kTurbo, hi > lo ? (value(v) - lo) / (hi - lo) : 0.5);
    std_msgs::ColorRGBA c;
    c.r = rgb.r / 255.0f;
    c.g = rgb.g / 255.0f;
    c.b = rgb.b / 255.0f;
    c.a = 1.0f;
    m.colors.push_back(c);
  }
  return m;
}

}  // namespace conversions
}  // namespace hull_modelling
