// Marching cubes on a hull-sized analytic TSDF: a full mesh, the welded combined
// mesh, and incremental updates of 20 changed blocks (issue 5: under 10 ms).

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/tsdf/layer.h"
#include "hull_modelling/tsdf/mesher.h"

using namespace hull_modelling;

namespace {

// An 80 m x 15 m x 10 m box with edges rounded to 2 m, centred at the origin.
float hullSdf(const Eigen::Vector3f& p) {
  const float rounding = 2.0f;
  const Eigen::Vector3f half =
      Eigen::Vector3f(40.0f, 7.5f, 5.0f) - Eigen::Vector3f::Constant(rounding);
  const Eigen::Vector3f q = p.cwiseAbs() - half;
  return q.cwiseMax(0.0f).norm() + std::min(q.maxCoeff(), 0.0f) - rounding;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main() {
  const float voxel = 0.10f;
  const float trunc = 3.0f * voxel;
  tsdf::TsdfLayer layer(voxel, 16);
  const float block = layer.blockSize();
  const float reach = trunc + 0.5f * std::sqrt(3.0f) * block;
  const tsdf::Index3 lo = layer.blockIndexOfGlobal(layer.globalIndexOf({-41.f, -8.5f, -6.f}));
  const tsdf::Index3 hi = layer.blockIndexOfGlobal(layer.globalIndexOf({41.f, 8.5f, 6.f}));
  // Voxels within the truncation band are observed, the others never were, as
  // after integrating sweeps without carving.
  for (int z = lo.z(); z <= hi.z(); ++z) {
    for (int y = lo.y(); y <= hi.y(); ++y) {
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const tsdf::Index3 b(x, y, z);
        const Eigen::Vector3f centre = (b.cast<float>() + Eigen::Vector3f::Constant(0.5f)) * block;
        if (std::abs(hullSdf(centre)) > reach) continue;
        tsdf::Block& blk = layer.allocateBlock(b);
        const int n = blk.voxelsPerSide();
        for (int k = 0; k < n; ++k) {
          for (int j = 0; j < n; ++j) {
            for (int i = 0; i < n; ++i) {
              const tsdf::Index3 local(i, j, k);
              const float d = hullSdf(layer.voxelCentre(b * n + local));
              tsdf::TsdfVoxel& v = blk.voxel(local);
              if (std::abs(d) < trunc) {
                v.distance = d;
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
  bench::info("mesher.layer_blocks", layer.blockCount(), "blocks");

  tsdf::MeshIntegrator mesher(&layer);
  std::vector<double> full;
  for (int rep = 0; rep < 3; ++rep) {
    common::Stopwatch watch;
    mesher.update(false);
    full.push_back(watch.seconds() * 1e3);
  }
  bench::info("mesher.full_mesh", median(full), "ms");
  bench::info("mesher.full_mesh_triangles", mesher.triangleCount(), "triangles");

  tsdf::MesherConfig single_config;
  single_config.num_threads = 1;
  tsdf::MeshIntegrator single(&layer, single_config);
  common::Stopwatch single_watch;
  single.update(false, false);
  bench::info("mesher.full_mesh_1_thread", single_watch.seconds() * 1e3, "ms");

  common::Stopwatch combine_watch;
  const common::TriangleMesh combined = mesher.combinedMesh();
  bench::info("mesher.combined_mesh", combine_watch.seconds() * 1e3, "ms");
  bench::info("mesher.combined_mesh_vertices", combined.vertices.size(), "vertices");
  const bool consistent = combined.triangles.size() == mesher.triangleCount();

  // Incremental: patches of blocks on the hull's side, dented by 2 cm, as a sweep
  // along the side would change them.
  const int side_block = layer.blockIndexOfGlobal(layer.globalIndexOf({0.f, 7.5f, 0.f})).y();
  const int first_block = static_cast<int>(std::floor(-30.0f / block));
  const auto dent = [&](int x0, int nx, int nz) -> size_t {
    size_t count = 0;
    for (int dx = 0; dx < nx; ++dx) {
      for (int dz = -nz / 2; dz < nz - nz / 2; ++dz) {
        tsdf::Block* b = layer.block(tsdf::Index3(x0 + dx, side_block, dz));
        if (b == nullptr) continue;
        for (auto& v : b->voxels()) {
          if (v.weight > 0.0f) v.distance -= 0.02f;
        }
        b->updated = true;
        ++count;
      }
    }
    return count;
  };
  const auto run = [&](int nx, int nz, const char* name, bool target) {
    std::vector<double> times;
    size_t changed = 0, remeshed = 0;
    for (int rep = 0; rep < 20; ++rep) {
      changed += dent(first_block + rep * 2, nx, nz);
      common::Stopwatch watch;
      mesher.update();
      times.push_back(watch.seconds() * 1e3);
      remeshed += mesher.remeshedCount();
    }
    const std::string prefix = std::string("mesher.incremental_") + name;
    bench::info(prefix + "_changed_blocks", changed / 20.0, "blocks");
    bench::info(prefix + "_remeshed_blocks", remeshed / 20.0, "blocks");
    if (target) {
      bench::report(prefix, median(times), "ms", 10.0, false);
    } else {
      bench::info(prefix, median(times), "ms");
    }
  };
  run(5, 4, "20_blocks", true);
  run(20, 6, "120_blocks", false);
  return consistent ? 0 : 1;
}
