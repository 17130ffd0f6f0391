// leica_export EXPORT.xml --out OUT.ply|.pcd [--mesh MESH.ply] [--scan NAME]
//
// Converts a Leica total station export (XML and SDB files) to a point cloud
// and, optionally, the grid mesh of its scans. Points are written relative to
// the frame origin printed on success (the first setup's origin), so float32
// files keep millimetre precision far from the grid origin.

#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "hull_modelling/common/cloud_io.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/pcd_io.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/leica/conversion.h"
#include "hull_modelling/leica/export.h"

using namespace hull_modelling;

namespace {

struct Options {
  std::string xml;
  std::string out;
  std::string mesh;
  std::string scan;
  leica::GridMeshConfig mesh_config;
};

int run(const Options& options) {
  const std::string out_ext = common::fileExtension(options.out);
  if (out_ext != ".ply" && out_ext != ".pcd") {
    throw common::FormatError(options.out + ": unknown cloud format '" + out_ext +
                              "' (expected .ply or .pcd)");
  }
  if (!options.mesh.empty() && common::fileExtension(options.mesh) != ".ply") {
    throw common::FormatError(options.mesh + ": the mesh is written as PLY (expected .ply)");
  }
  leica::ReadOptions read;
  read.only_scan = options.scan;
  const leica::Export data = leica::readExport(options.xml, read);
  const Eigen::Vector3d origin = data.defaultOrigin();

  common::PointCloud cloud;
  if (options.scan.empty()) {
    cloud = leica::mergedCloud(data, origin);
  } else {
    const auto found = data.findScan(options.scan);
    cloud = leica::toPointCloud(found.second->points, found.first->origin(), origin);
    cloud.stamp = found.second->start_time;
  }
  cloud.frame_id = "leica";
  if (out_ext == ".ply") {
    common::writePly(options.out, cloud);
  } else {
    common::writePcd(options.out, cloud);
  }

  size_t scans = 0;
  for (const leica::InstrumentSetup& setup : data.setups) {
    for (const leica::Scan& scan : setup.scans) scans += scan.loaded ? 1 : 0;
  }
  size_t triangles = 0;
  if (!options.mesh.empty()) {
    common::TriangleMesh mesh;
    common::ProgressReporter progress("grid mesh", scans);
    for (const leica::InstrumentSetup& setup : data.setups) {
      for (const leica::Scan& scan : setup.scans) {
        if (!scan.loaded) continue;
        leica::appendMesh(
            &mesh, leica::gridMesh(scan.points, setup.origin(), origin, options.mesh_config));
        progress.increment();
      }
    }
    progress.finish();
    common::writePly(options.mesh, mesh);
    triangles = mesh.triangles.size();
  }
  std::printf("leica_export: %zu points of %zu scan(s) to %s", cloud.size(), scans,
              options.out.c_str());
  if (!options.mesh.empty()) std::printf(", %zu triangles to %s", triangles, options.mesh.c_str());
  std::printf("; frame origin (east north height) %.4f %.4f %.4f\n", origin.x(), origin.y(),
              origin.z());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  CLI::App app{"Converts a Leica total station export (XML + SDB) to a point cloud and mesh."};
  app.add_option("export", options.xml, "the export's XML file")->required();
  app.add_option("--out,-o", options.out, "cloud to write (.ply or .pcd)")->required();
  app.add_option("--mesh,-m", options.mesh, "grid mesh to write (.ply)");
  app.add_option("--scan,-s", options.scan, "convert only the scan of this name");
  app.add_option("--max-range-step", options.mesh_config.max_range_step,
                 "mesh: range difference (m) allowed between grid neighbours")
      ->capture_default_str();
  app.add_option("--max-range-step-ratio", options.mesh_config.max_range_step_ratio,
                 "mesh: further allowance per metre of range")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "leica_export: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "leica_export: %s\n", e.what());
    return 1;
  }
}
