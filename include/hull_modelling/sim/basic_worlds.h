#pragma once

// Small simulated worlds for tests and benches: quads, a wall, an empty world
// with or without the water surface, and a sonar pose from its forward and up
// axes.

#include <Eigen/Geometry>

#include "hull_modelling/sim/world.h"

namespace hull_modelling {
namespace sim {

// Adds the quad a, b, c, d (counter-clockwise seen from the front) to a part.
inline void addQuad(WorldPart& part, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                    const Eigen::Vector3f& c, const Eigen::Vector3f& d, Material m) {
  const int base = static_cast<int>(part.mesh.vertices.size());
  for (const Eigen::Vector3f& p : {a, b, c, d}) part.mesh.vertices.push_back(p);
  part.mesh.vertices.width = static_cast<uint32_t>(part.mesh.vertices.size());
  part.mesh.triangles.emplace_back(base, base + 1, base + 2);
  part.mesh.triangles.emplace_back(base, base + 2, base + 3);
  part.materials.push_back(m);
  part.materials.push_back(m);
}

// A world with nothing in it but, optionally, the water surface at z = 0.
inline World emptyWorld(bool water) {
  World w;
  w.name = "empty";
  w.has_water = water;
  w.water_level = 0.0;
  return w;
}

// A 100 m x 100 m steel wall in the plane x = d of `earth` (hull = earth).
inline World wallWorld(double d) {
  World w = emptyWorld(false);
  w.name = "wall";
  const float x = static_cast<float>(d);
  addQuad(w.structure, {x, -50, -50}, {x, 50, -50}, {x, 50, 50}, {x, -50, 50}, Material::kHull);
  return w;
}

// A sonar at `origin` looking along `forward` with `up` as its x axis.
inline Eigen::Isometry3d sonarPose(const Eigen::Vector3d& origin, const Eigen::Vector3d& forward,
                                   const Eigen::Vector3d& up) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = (up - up.dot(z) * z).normalized();
  t.linear().col(0) = x;
  t.linear().col(1) = z.cross(x);
  t.linear().col(2) = z;
  t.translation() = origin;
  return t;
}

}  // namespace sim
}  // namespace hull_modelling
