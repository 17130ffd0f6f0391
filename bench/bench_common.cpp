// Throughput of the shared I/O: decoding ouster-layout sweeps and PLY files.

#include <cstdio>
#include <random>

#include "bench_support.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/point_fields.h"
#include "hull_modelling/common/timing.h"

using namespace hull_modelling;

int main() {
  // An OS1-128 sized sweep in the ouster-ros layout.
  common::PointCloud sweep;
  sweep.width = 1024;
  sweep.height = 128;
  const size_t n = sweep.width * sweep.height;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-50.f, 50.f);
  for (size_t i = 0; i < n; ++i) sweep.points.emplace_back(u(rng), u(rng), u(rng));
  sweep.intensity.assign(n, 1.f);
  sweep.time.assign(n, 0.05);
  sweep.ring.assign(n, 3);
  sweep.reflectivity.assign(n, 4);
  sweep.ambient.assign(n, 5);
  sweep.range_mm.assign(n, 6000);
  const common::PointLayout layout = common::layoutFor(sweep);
  const std::vector<uint8_t> data = common::encodePoints(sweep, layout);
  const int reps = 20;
  common::Stopwatch watch;
  size_t valid = 0;
  for (int r = 0; r < reps; ++r) {
    valid += common::decodePoints(layout, data.data(), data.size(), 1024, 128, 1024 * 48).size();
  }
  bench::info("common.decode_ouster_sweep", valid / watch.seconds() / 1e6, "Mpoints/s");

  // PLY round trip of a 2-million-vertex coloured cloud.
  common::PointCloud cloud;
  for (size_t i = 0; i < 2000000; ++i) cloud.points.emplace_back(u(rng), u(rng), u(rng));
  cloud.width = static_cast<uint32_t>(cloud.size());
  cloud.colors.assign(cloud.size(), common::Rgb{1, 2, 3});
  const std::string path = "/tmp/hull_modelling_bench_common.ply";
  watch.restart();
  common::writePly(path, cloud);
  bench::info("common.ply_write", cloud.size() / watch.seconds() / 1e6, "Mpoints/s");
  watch.restart();
  const common::TriangleMesh back = common::readPly(path);
  bench::info("common.ply_read", back.vertices.size() / watch.seconds() / 1e6, "Mpoints/s");
  std::remove(path.c_str());
  return back.vertices.size() == cloud.size() ? 0 : 1;
}
