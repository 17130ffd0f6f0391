#include "hull_modelling/ros/mesh_conversions.h"

#include <string>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace conversions {

namespace {

void checkMesh(size_t vertex_count, const std::vector<Eigen::Vector3i>& triangles,
               size_t colour_count) {
  if (colour_count != 0 && colour_count != vertex_count) {
    throw common::FormatError("mesh has " + std::to_string(colour_count) + " colours for " +
                              std::to_string(vertex_count) + " vertices");
  }
  for (size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int i = triangles[t][k];
      if (i < 0 || static_cast<size_t>(i) >= vertex_count) {
        throw common::FormatError("mesh triangle " + std::to_string(t) + " refers to vertex " +
                                  std::to_string(i) + " of " + std::to_string(vertex_count));
      }
    }
  }
}

geometry_msgs::Point point(const Eigen::Vector3f& v) {
  geometry_msgs::Point p;
  p.x = v.x();
  p.y = v.y();
  p.z = v.z();
  return p;
}

void fillMarker(const std::vector<Eigen::Vector3f>& vertices,
                const std::vector<Eigen::Vector3i>& triangles,
                const std::vector<common::Rgb>& colours, const std_msgs::ColorRGBA& colour,
                visualization_msgs::Marker* m) {
  checkMesh(vertices.size(), triangles, colours.size());
  m->type = visualization_msgs::Marker::TRIANGLE_LIST;
  m->action = visualization_msgs::Marker::ADD;
  m->pose = geometry_msgs::Pose();
  m->pose.orientation.w = 1.0;
  m->scale.x = m->scale.y = m->scale.z = 1.0;
  m->color = colour;
  m->points.clear();
  m->colors.clear();
  m->points.reserve(3 * triangles.size());
  if (!colours.empty()) m->colors.reserve(3 * triangles.size());
  for (const Eigen::Vector3i& t : triangles) {
    for (int k = 0; k < 3; ++k) {
      m->points.push_back(point(vertices[t[k]]));
      if (!colours.empty()) {
        const common::Rgb& c = colours[t[k]];
        m->colors.push_back(colourRgba(c.r / 255.f, c.g / 255.f, c.b / 255.f, colour.a));
      }
    }
  }
}

shape_msgs::Mesh shapeMsg(const std::vector<Eigen::Vector3f>& vertices,
                          const std::vector<Eigen::Vector3i>& triangles) {
  checkMesh(vertices.size(), triangles, 0);
  shape_msgs::Mesh msg;
  msg.vertices.reserve(vertices.size());
  for (const Eigen::Vector3f& v : vertices) msg.vertices.push_back(point(v));
  msg.triangles.resize(triangles.size());
  for (size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      msg.triangles[t].vertex_indices[k] = static_cast<uint32_t>(triangles[t][k]);
    }
  }
  return msg;
}

}  // namespace

void toMarker(const tsdf::BlockMesh& mesh, const std_msgs::ColorRGBA& colour,
              visualization_msgs::Marker* marker) {
  fillMarker(mesh.vertices, mesh.triangles, mesh.colours, colour, marker);
}

void toMarker(const common::TriangleMesh& mesh, const std_msgs::ColorRGBA& colour,
              visualization_msgs::Marker* marker) {
  fillMarker(mesh.vertices.points, mesh.triangles, mesh.vertices.colors, colour, marker);
}

shape_msgs::Mesh toShapeMsg(const tsdf::BlockMesh& mesh) {
  return shapeMsg(mesh.vertices, mesh.triangles);
}

shape_msgs::Mesh toShapeMsg(const common::TriangleMesh& mesh) {
  return shapeMsg(mesh.vertices.points, mesh.triangles);
}

common::TriangleMesh fromShapeMsg(const shape_msgs::Mesh& msg) {
  common::TriangleMesh mesh;
  mesh.vertices.points.reserve(msg.vertices.size());
  for (const geometry_msgs::Point& p : msg.vertices) {
    const Eigen::Vector3f v(static_cast<float>(p.x), static_cast<float>(p.y),
                            static_cast<float>(p.z));
    if (!v.allFinite()) {
      throw common::FormatError("mesh vertex " + std::to_string(mesh.vertices.points.size()) +
                                " is not finite");
    }
    mesh.vertices.points.push_back(v);
  }
  mesh.vertices.width = static_cast<uint32_t>(mesh.vertices.points.size());
  mesh.triangles.reserve(msg.triangles.size());
  for (const shape_msgs::MeshTriangle& t : msg.triangles) {
    mesh.triangles.emplace_back(static_cast<int>(t.vertex_indices[0]),
                                static_cast<int>(t.vertex_indices[1]),
                                static_cast<int>(t.vertex_indices[2]));
  }
  checkMesh(mesh.vertices.points.size(), mesh.triangles, 0);
  return mesh;
}

std_msgs::ColorRGBA colourRgba(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

}  // namespace conversions
}  // namespace hull_modelling
