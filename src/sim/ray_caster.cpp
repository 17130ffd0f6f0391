#include "hull_modelling/sim/ray_caster.h"

#include <embree3/rtcore.h>

#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>

#include "hull_modelling/mesh/closest_point.h"

namespace hull_modelling {
namespace sim {

struct RayCaster::Scenes {
  RTCDevice device = nullptr;
  RTCScene structure = nullptr;
  RTCScene surroundings = nullptr;
  std::once_flag closest_once;  // the point-query BVH is built on first use
  std::unique_ptr<mesh::ClosestPointQuery> closest;

  ~Scenes() {
    if (structure) rtcReleaseScene(structure);
    if (surroundings) rtcReleaseScene(surroundings);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

RTCScene buildScene(RTCDevice device, const WorldPart& part) {
  RTCScene scene = rtcNewScene(device);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  // Watertight intersection: a ray along an edge that two triangles share hits
  // one of them (the default, faster test lets a few slip through between).
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  if (!part.mesh.triangles.empty()) {
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    const auto& points = part.mesh.vertices.points;
    float* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), points.size()));
    for (size_t i = 0; i < points.size(); ++i) {
      v[3 * i] = points[i].x();
      v[3 * i + 1] = points[i].y();
      v[3 * i + 2] = points[i].z();
    }
    const auto& triangles = part.mesh.triangles;
    unsigned* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), triangles.size()));
    for (size_t i = 0; i < triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(triangles[i][k]);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
  }
  rtcCommitScene(scene);
  return scene;
}

struct LocalHit {
  bool hit = false;
  float t = 0.f;
  Eigen::Vector3f normal;
  unsigned prim = 0;
};

LocalHit intersect(RTCScene scene, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min,
                   double t_max) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = static_cast<float>(t_min);
  rh.ray.tfar = static_cast<float>(t_max);
  rh.ray.time = 0.f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, &context, &rh);
  LocalHit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.hit = true;
  h.t = rh.ray.tfar;
  h.normal = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  h.prim = rh.hit.primID;
  return h;
}

}  // namespace

double RayCaster::distanceToStructure(const Eigen::Vector3d& p, double max_distance) const {
  if (world_.structure.mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  std::call_once(scenes_->closest_once, [this] {
    scenes_->closest = std::make_unique<mesh::ClosestPointQuery>(world_.structure.mesh);
  });
  return scenes_->closest->closest(p, max_distance).distance;
}

RayCaster::RayCaster(const World& world) : world_(world), scenes_(std::make_unique<Scenes>()) {
  scenes_->device = rtcNewDevice("threads=1");
  if (!scenes_->device) {
    throw std::runtime_error("cannot create an Embree device (error " +
                             std::to_string(rtcGetDeviceError(nullptr)) + ")");
  }
  scenes_->structure = buildScene(scenes_->device, world.structure);
  scenes_->surroundings = buildScene(scenes_->device, world.surroundings);
  setState(world.earth_T_hull, world.water_level);
}

RayCaster::~RayCaster() = default;

void RayCaster::setState(const Eigen::Isometry3d& earth_T_hull, double water_level) {
  earth_T_hull_ = earth_T_hull;
  hull_T_earth_ = earth_T_hull.inverse();
  water_level_ = water_level;
}

RayHit RayCaster::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                       double t_min, double t_max, WaterMode water) const {
  RayHit out;
  double best = t_max;
  if (world_.has_water && water == WaterMode::kStop && std::abs(direction.z()) > 1e-12) {
    const double t = (water_level_ - origin.z()) / direction.z();
    const Eigen::Vector3d p = origin + t * direction;
    const bool inside = world_.water_radius <= 0 ||
                        (p.head<2>() - world_.water_centre).norm() <= world_.water_radius;
    if (t > t_min && t < best && inside) {
      best = t;
      out.hit = true;
      out.distance = t;
      out.material = Material::kWater;
      out.normal = Eigen::Vector3d(0, 0, direction.z() < 0 ? 1 : -1);
      out.point = p;
      out.local_point = out.point;
      out.on_structure = false;
    }
  }
  const Eigen::Vector3d o_hull = hull_T_earth_ * origin;
  const Eigen::Vector3d d_hull = hull_T_earth_.linear() * direction;
  const LocalHit a = intersect(scenes_->structure, o_hull, d_hull, t_min, best);
  if (a.hit && a.t < best) {
    best = a.t;
    out.hit = true;
    out.distance = a.t;
    out.on_structure = true;
    out.triangle = a.prim;
    out.material = world_.structure.materials[a.prim];
    out.local_point = o_hull + double(a.t) * d_hull;
    out.point = origin + double(a.t) * direction;
    out.normal = (earth_T_hull_.linear() * a.normal.cast<double>()).normalized();
  }
  const LocalHit b = intersect(scenes_->surroundings, origin, direction, t_min, best);
  if (b.hit && b.t < best) {
    out.hit = true;
    out.distance = b.t;
    out.on_structure = false;
    out.triangle = b.prim;
    out.material = world_.surroundings.materials[b.prim];
    out.point = origin + double(b.t) * direction;
    out.local_point = out.point;
    out.normal = b.normal.cast<double>().normalized();
  }
  if (out.hit && out.normal.dot(direction) > 0) out.normal = -out.normal;
  return out;
}

}  // namespace sim
}  // namespace hull_modelling
