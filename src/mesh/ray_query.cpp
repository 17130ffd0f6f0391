#include "hull_modelling/mesh/ray_query.h"

#include <cmath>
#include <stdexcept>

#include "embree_scene.h"

namespace hull_modelling {
namespace mesh {

struct RayQuery::Impl {
  std::unique_ptr<EmbreeScene> embree;
};

RayQuery::RayQuery(const common::TriangleMesh& mesh) : impl_(std::make_unique<Impl>()) {
  if (mesh.triangles.empty()) throw std::invalid_argument("ray query: the mesh has no triangles");
  mesh.validate();
  impl_->embree = std::make_unique<EmbreeScene>(mesh, RTC_BUILD_QUALITY_MEDIUM, true);
  triangles_ = mesh.triangles.size();
}

RayQuery::~RayQuery() = default;

MeshHit RayQuery::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                            double t_min, double t_max) const {
  MeshHit out;
  if (!origin.allFinite() || !direction.allFinite() || direction.squaredNorm() == 0.0 ||
      !(t_max > t_min)) {
    return out;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.dir_x = static_cast<float>(direction.x());
  rh.ray.dir_y = static_cast<float>(direction.y());
  rh.ray.dir_z = static_cast<float>(direction.z());
  rh.ray.tnear = static_cast<float>(std::max(0.0, t_min));
  rh.ray.tfar =
      std::isfinite(t_max) ? static_cast<float>(t_max) : std::numeric_limits<float>::infinity();
  rh.ray.time = 0.f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->embree->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.distance = rh.ray.tfar;
  out.point = origin + out.distance * direction;
  out.triangle = rh.hit.primID;
  out.normal = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
  if (out.normal.dot(direction) > 0) out.normal = -out.normal;
  return out;
}

void RayQuery::occluded(const Eigen::Vector3f& origin, const std::vector<Eigen::Vector3f>& targets,
                        float margin, std::vector<uint8_t>* blocked) const {
  blocked->assign(targets.size(), 0);
  if (targets.empty()) return;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  constexpr size_t kBatch = 256;
  RTCRay rays[kBatch];
  size_t index[kBatch];
  for (size_t begin = 0; begin < targets.size(); begin += kBatch) {
    const size_t end = std::min(targets.size(), begin + kBatch);
    unsigned n = 0;
    for (size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f d = targets[i] - origin;
      const float length = d.norm();
      if (!(length > margin)) continue;  // too near to be blocked (or not finite)
      RTCRay& r = rays[n];
      r.org_x = origin.x();
      r.org_y = origin.y();
      r.org_z = origin.z();
      r.dir_x = d.x() / length;
      r.dir_y = d.y() / length;
      r.dir_z = d.z() / length;
      r.tnear = 0.f;
      r.tfar = length - margin;
      r.time = 0.f;
      r.mask = 0xffffffffu;
      r.id = n;
      r.flags = 0;
      index[n++] = i;
    }
    if (n == 0) continue;
    rtcOccluded1M(impl_->embree->scene, &context, rays, n, sizeof(RTCRay));
    // An occluded ray has its tfar set to -inf.
    for (unsigned k = 0; k < n; ++k) (*blocked)[index[k]] = rays[k].tfar < 0.f;
  }
}

}  // namespace mesh
}  // namespace hull_modelling
