#include "hull_modelling/ros/footprint_conversions.h"

#include <cstdio>

#include <tf2_eigen/tf2_eigen.h>

#include "hull_modelling/ros/mesh_conversions.h"

namespace hull_modelling {
namespace conversions {

void appendFootprintMarkers(const frames::Footprint& f, const std::string& frame, double size,
                            visualization_msgs::MarkerArray* markers) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame;
  m.header.stamp.fromSec(f.stamp);
  m.id = static_cast<int>(f.sequence);
  m.pose.orientation.w = 1.0;
  m.color = f.defect ? colourRgba(1, 0, 0) : colourRgba(1, 1, 0);
  m.ns = "hits";
  m.type = visualization_msgs::Marker::SPHERE;
  m.scale.x = m.scale.y = m.scale.z = size;
  m.pose.position = tf2::toMsg(f.hit);
  markers->markers.push_back(m);

  m.ns = "outlines";
  m.type = visualization_msgs::Marker::LINE_STRIP;
  m.scale.x = 0.2 * size;
  m.pose.position = geometry_msgs::Point();
  for (int k = 0; k <= 4; ++k) {
    if (f.outline[k % 4].allFinite()) m.points.push_back(tf2::toMsg(f.outline[k % 4]));
  }
  markers->markers.push_back(m);

  m.ns = "labels";
  m.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
  m.action = f.defect ? visualization_msgs::Marker::ADD : visualization_msgs::Marker::DELETE;
  m.points.clear();
  m.scale.z = size;
  m.pose.position = tf2::toMsg(Eigen::Vector3d(f.hit + 1.5 * size * f.normal));
  char score[32];
  std::snprintf(score, sizeof(score), " %.2f", f.score);
  m.text = f.label + score;
  markers->markers.push_back(m);
}

visualization_msgs::Marker coverageMarker(const common::TriangleMesh& mesh,
                                          const frames::CoverageResult& result,
                                          const std::string& frame) {
  visualization_msgs::Marker m;
  toMarker(frames::coverageMesh(mesh, result), colourRgba(0.5f, 0.5f, 0.5f), &m);
  m.header.frame_id = frame;
  m.ns = "coverage";
  return m;
}

}  // namespace conversions
}  // namespace hull_modelling
