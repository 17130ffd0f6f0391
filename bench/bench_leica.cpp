// Leica export import speed: a large simulated export (two setups, colour and
// colourless scans) is written with the module's writer, then parsed from a
// warm page cache. Target (issue 7): at least 50 million points per second.

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/leica/conversion.h"
#include "hull_modelling/leica/export.h"

using namespace hull_modelling;

namespace {

// A scan of a cylinder of radius 20 m around the instrument, `columns` x `rows`.
leica::ScanPoints cylinderScan(int columns, int rows, bool colour) {
  leica::ScanPoints p;
  p.resize(static_cast<size_t>(columns) * rows, colour);
  size_t i = 0;
  for (int v = 0; v < rows; ++v) {
    const float z = -10.f + 20.f * v / rows;
    for (int h = 0; h < columns; ++h, ++i) {
      const float a = 6.2831853f * h / columns;
      p.xyz[i] = Eigen::Vector3f(20.f * std::cos(a), 20.f * std::sin(a), z);
      p.intensity[i] = static_cast<uint16_t>(i * 7);
      p.snr[i] = static_cast<uint16_t>(i * 3);
      p.h_index[i] = static_cast<uint16_t>(h);
      p.v_index[i] = static_cast<uint16_t>(v);
      if (colour) p.colors[i] = common::Rgb{uint8_t(h), uint8_t(v), uint8_t(i)};
    }
  }
  return p;
}

}  // namespace

int main() {
  const std::string folder = "/tmp/hull_modelling_bench_leica";
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  const std::string xml = folder + "/export.xml";

  // 4 scans of 8000 x 1000 points: 32 million points, about 690 MB of SDB.
  const int columns = 8000, rows = 1000;
  {
    leica::Export data;
    const leica::SdbLayout layouts[] = {
        leica::SdbLayout::kHeader520Record23Rgb, leica::SdbLayout::kHeader520Record20,
        leica::SdbLayout::kHeader520Record24Rgb, leica::SdbLayout::kHeader504Record20};
    for (int s = 0; s < 2; ++s) {
      leica::InstrumentSetup setup;
      setup.id = "setup" + std::to_string(s);
      setup.station = Eigen::Vector3d(2600000.0 + 30 * s, 1200000.0, 410.0);
      setup.instrument_height = 1.6;
      for (int k = 0; k < 2; ++k) {
        leica::Scan scan;
        scan.name = "scan" + std::to_string(2 * s + k);
        scan.layout = layouts[2 * s + k];
        scan.points = cylinderScan(columns, rows, leica::sdbHasColour(scan.layout));
        setup.scans.push_back(std::move(scan));
      }
      data.setups.push_back(std::move(setup));
    }
    common::Stopwatch watch;
    leica::writeExport(xml, data);
    bench::info("leica.write", data.scanPointCount() / watch.seconds() / 1e6, "Mpoints/s");
  }

  // Warm the page cache, then take the best of a few parses.
  size_t points = leica::readExport(xml).scanPointCount();
  double best = 1e30;
  for (int rep = 0; rep < 5; ++rep) {
    common::Stopwatch watch;
    const leica::Export data = leica::readExport(xml);
    best = std::min(best, watch.seconds());
    points = data.scanPointCount();
  }
  bench::info("leica.points", static_cast<double>(points), "points");
  const bool met = bench::report("leica.parse", points / best / 1e6, "Mpoints/s", 50.0, true);

  // The conversions that follow in the node and the tool (best of 3), for information.
  const leica::Export data = leica::readExport(xml);
  double best_cloud = 1e30, best_mesh = 1e30;
  size_t triangles = 0;
  const leica::Scan& scan = data.setups[0].scans[0];
  for (int rep = 0; rep < 3; ++rep) {
    common::Stopwatch watch;
    const common::PointCloud cloud = leica::mergedCloud(data, data.defaultOrigin());
    best_cloud = std::min(best_cloud, watch.seconds() / cloud.size());
  }
  for (int rep = 0; rep < 3; ++rep) {
    common::Stopwatch watch;
    const common::TriangleMesh mesh =
        leica::gridMesh(scan.points, data.setups[0].origin(), data.defaultOrigin());
    best_mesh = std::min(best_mesh, watch.seconds() / scan.points.size());
    triangles = mesh.triangles.size();
  }
  bench::info("leica.to_point_cloud", 1e-6 / best_cloud, "Mpoints/s");
  bench::info("leica.grid_mesh", 1e-6 / best_mesh, "Mpoints/s");

  std::filesystem::remove_all(folder);
  const bool ok = points == 4ull * columns * rows && triangles > 0;
  if (!ok) std::fprintf(stderr, "bench_leica: unexpected point or triangle count\n");
  (void)met;  // scripts/bench reads the verdict from the BENCH line
  return ok ? 0 : 1;
}
