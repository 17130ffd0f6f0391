#pragma once

// An Embree 3 device and a scene of one triangle mesh, shared by the mesh
// module's queries (closest points, rays). Internal: keeps Embree out of the
// public headers.

#include <embree3/rtcore.h>

#include <stdexcept>
#include <string>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace mesh {

struct EmbreeScene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;

  /// The triangles of `mesh` (single precision, as Embree holds them); `robust`
  /// asks for watertight ray tests (a ray along a shared edge hits one of its
  /// triangles). Throws std::runtime_error when Embree cannot start.
  EmbreeScene(const common::TriangleMesh& mesh, RTCBuildQuality quality, bool robust) {
    device = rtcNewDevice(nullptr);
    if (!device) {
      throw std::runtime_error("cannot create an Embree device (error " +
                               std::to_string(rtcGetDeviceError(nullptr)) + ")");
    }
    scene = rtcNewScene(device);
    rtcSetSceneBuildQuality(scene, quality);
    if (robust) rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    const auto& points = mesh.vertices.points;
    float* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), points.size()));
    for (size_t i = 0; i < points.size(); ++i) {
      v[3 * i] = points[i].x();
      v[3 * i + 1] = points[i].y();
      v[3 * i + 2] = points[i].z();
    }
    unsigned* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), mesh.triangles.size()));
    for (size_t i = 0; i < mesh.triangles.size(); ++i) {
      for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(scene);
  }
  ~EmbreeScene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;
};

}  // namespace mesh
}  // namespace hull_modelling
