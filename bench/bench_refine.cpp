// Full refinement (mesh::refineMesh with the defaults) of a marching-cubes hull
// mesh at 0.10 m: an analytic TSDF of a rounded box with noisy distances, seen
// only below 4 m (an open surface), with 40 unobserved patches (holes) and 40 small
// spheres floating beside it (isolated parts). `bench_refine RAW.ply` also
// writes the raw mesh, to try refine_mesh on.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/mesh/refine.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"

using namespace hull_modelling;

namespace {

const Eigen::Vector3f kHalf(50.0f, 10.0f, 7.0f);  // a 100 m x 20 m x 14 m hull

float boxSdf(const Eigen::Vector3f& p) {
  const float rounding = 2.0f;
  const Eigen::Vector3f half = kHalf - Eigen::Vector3f::Constant(rounding);
  const Eigen::Vector3f q = p.cwiseAbs() - half;
  return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f) - rounding;
}

struct Scene {
  std::vector<Eigen::Vector3f> holes;  // unobserved balls on the side
  std::vector<float> hole_radii;       // 0.1 to 0.25 m
  std::vector<Eigen::Vector3f> blobs;  // floating balls of radius 0.15 m
};

float sceneSdf(const Scene& s, const Eigen::Vector3f& p) {
  float d = boxSdf(p);
  for (const Eigen::Vector3f& b : s.blobs) d = std::min(d, (p - b).norm() - 0.15f);
  return d;
}

bool observed(const Scene& s, const Eigen::Vector3f& p) {
  if (p.z() > 4.0f) return false;
  for (size_t i = 0; i < s.holes.size(); ++i) {
    if ((p - s.holes[i]).norm() < s.hole_radii[i]) return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const float voxel = 0.10f;
  const float trunc = 3.0f * voxel;
  Scene scene;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> along(-45.0f, 45.0f), up(-5.0f, 3.0f);
  std::uniform_real_distribution<float> radius(0.1f, 0.25f);
  for (int i = 0; i < 40; ++i) {
    scene.holes.emplace_back(along(rng), kHalf.y(), up(rng));
    scene.hole_radii.push_back(radius(rng));
  }
  for (int i = 0; i < 40; ++i) scene.blobs.emplace_back(along(rng), -kHalf.y() - 1.0f, up(rng));
  std::normal_distribution<float> noise(0.0f, 0.01f);

  tsdf::TsdfLayer layer(voxel, 16);
  const float block = layer.blockSize();
  const float reach = trunc + 0.5f * std::sqrt(3.0f) * block;
  const Eigen::Vector3f margin = Eigen::Vector3f::Constant(1.5f);
  const tsdf::Index3 lo = layer.blockIndexOfGlobal(layer.globalIndexOf(-kHalf - margin));
  const tsdf::Index3 hi = layer.blockIndexOfGlobal(layer.globalIndexOf(kHalf + margin));
  for (int z = lo.z(); z <= hi.z(); ++z) {
    for (int y = lo.y(); y <= hi.y(); ++y) {
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const tsdf::Index3 b(x, y, z);
        const Eigen::Vector3f centre = (b.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * block;
        if (std::abs(sceneSdf(scene, centre)) > reach) continue;
        tsdf::Block& blk = layer.allocateBlock(b);
        const int n = blk.voxelsPerSide();
        for (int k = 0; k < n; ++k) {
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
              const tsdf::Index3 local(i, j, k);
              const Eigen::Vector3f p = layer.voxelCentre(b * n + local);
              const float d = sceneSdf(scene, p);
              tsdf::TsdfVoxel& v = blk.voxel(local);
              if (std::abs(d) < trunc && observed(scene, p)) {
                v.distance = d + noise(rng);
                v.weight = 1.0f;
                v.r = 180;
                v.g = 60;
                v.b = 40;
              }
            }
          }
        }
        blk.updated = true;
      }
    }
  }
  tsdf::MeshIntegrator mesher(&layer);
  mesher.update(false);
  const common::TriangleMesh raw = mesher.combinedMesh();
  if (argc > 1) common::writePly(argv[1], raw);
  bench::info("refine.input_triangles", raw.triangles.size(), "triangles");
  bench::info("refine.input_vertices", raw.vertices.size(), "vertices");

  const mesh::RefineConfig config;
  mesh::RefineReport report;
  common::Stopwatch watch;
  const common::TriangleMesh refined = mesh::refineMesh(raw, config, &report);
  const double seconds = watch.seconds();
  std::fputs(mesh::formatRefineReport(report).c_str(), stdout);
  // Distance of the vertices to the true surface (the noise-free distance field).
  const auto rmsError = [&scene](const common::TriangleMesh& m) {
    double sq = 0.0;
    for (const Eigen::Vector3f& p : m.vertices.points) sq += std::pow(sceneSdf(scene, p), 2);
    return std::sqrt(sq / m.vertices.size());
  };
  const double raw_error = rmsError(raw), refined_error = rmsError(refined);
  bench::info("refine.surface_rms_error_raw", raw_error * 1e3, "mm");
  bench::info("refine.surface_rms_error_refined", refined_error * 1e3, "mm");
  bench::report("refine.surface_rms_error_ratio", refined_error / raw_error, "ratio", 0.8, false);
  bench::info("refine.components_removed", report.components_removed, "components");
  bench::info("refine.holes_filled", report.holes_filled, "holes");
  bench::info("refine.holes_left_open", report.holesLeftOpen(), "holes");
  bench::info("refine.mean_displacement", report.mean_displacement * 1e3, "mm");
  // An offline step on 2 cores: under 30 s per million triangles.
  const double per_million = seconds / (raw.triangles.size() * 1e-6);
  bench::info("refine.full", seconds, "s");
  const bool met =
      bench::report("refine.full_per_million_triangles", per_million, "s", 30.0, false);
  return met && refined.triangles.size() > 0 ? 0 : 1;
}
