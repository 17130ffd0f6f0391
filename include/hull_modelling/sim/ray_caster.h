#pragma once

// Ray casting against a World (Embree 3 behind a small interface).

#include <memory>

#include <Eigen/Geometry>

#include "hull_modelling/sim/world.h"

namespace hull_modelling {
namespace sim {

struct RayHit {
  bool hit = false;
  double distance = 0.0;        ///< along the unit ray direction, m
  Eigen::Vector3d normal;       ///< unit surface normal in the ray frame, facing the ray
  Eigen::Vector3d point;        ///< hit point in the ray frame
  Eigen::Vector3d local_point;  ///< hit point in the frame of the part that was hit
  Material material = Material::kWater;
  bool on_structure = false;  ///< the structure (hull frame) rather than the surroundings
  uint32_t triangle = 0;
};

/// What the water surface does to a ray that reaches it.
enum class WaterMode {
  kIgnore,  ///< rays pass through (the surface does not exist)
  kStop,    ///< the ray ends there (within World::water_radius): a hit of Material::kWater
};

/// Casts rays given in the `earth` frame against the structure, placed by
/// setStructurePose(), and the fixed surroundings. Thread-safe for casting.
class RayCaster {
 public:
  explicit RayCaster(const World& world);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// Where the structure is, and the height of the water surface (in `earth`).
  void setState(const Eigen::Isometry3d& earth_T_hull, double water_level);

  /// The closest hit in (t_min, t_max) along origin + t * direction (unit).
  RayHit cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_min,
              double t_max, WaterMode water = WaterMode::kIgnore) const;

  /// Distance from a point in `hull` to the nearest point of the structure's
  /// surface (exact point-to-triangle), or infinity beyond `max_distance`.
  double distanceToStructure(const Eigen::Vector3d& point_hull, double max_distance) const;

  const World& world() const { return world_; }

 private:
  struct Scenes;
  const World& world_;
  std::unique_ptr<Scenes> scenes_;
  Eigen::Isometry3d earth_T_hull_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d hull_T_earth_ = Eigen::Isometry3d::Identity();
  double water_level_ = 0.0;
};

}  // namespace sim
}  // namespace hull_modelling
