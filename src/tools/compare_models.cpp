// compare_models --model MESH.ply --reference CLOUD [options]
//
// Checks a model mesh against a reference (a Leica scan, a ground-truth cloud):
// crops both to the region they share, aligns the reference to the model
// (robust point-to-plane ICP with a coarse step), measures the exact distance
// of every reference point to the mesh and prints the statistics per outlier
// threshold as in the field reports (mesh::compareModels).

#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/file_path.h"
#include "hull_modelling/common/pcd_io.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/leica/conversion.h"
#include "hull_modelling/leica/export.h"
#include "hull_modelling/mesh/compare.h"

using namespace hull_modelling;

namespace {

struct Options {
  std::string model;
  std::string reference;
  std::string crop;
  std::string thresholds = "0.5,1,3,5";
  bool no_align = false;
  bool no_coarse = false;
  std::string json;
  std::string write_distances;
  std::string reference_origin;
  std::string initial_transform;
  std::string scan;
  std::string kernel = "cauchy";
  int threads = 0;
  double max_distance = std::numeric_limits<double>::infinity();
  int histogram_bins = 20;
  double histogram_max = 0.0;
  double region_margin = 0.5;
  size_t max_points = 20000;
  int max_iterations = 30;
};

/// The reference points relative to `origin`, subtracted in double precision
/// (a Leica export's grid coordinates need it). Sets *origin for a Leica export
/// without --reference-origin.
common::PointCloud readReference(const Options& o, Eigen::Vector3d* origin, bool origin_given) {
  const std::string ext = common::fileExtension(o.reference);
  common::PointCloud cloud;
  if (ext == ".xml") {
    leica::ReadOptions ro;
    ro.only_scan = o.scan;
    const leica::Export data = leica::readExport(o.reference, ro);
    if (data.scanPointCount() == 0) {
      throw common::FormatError(o.reference + ": the Leica export has no scan points");
    }
    if (!origin_given) *origin = data.defaultOrigin();
    cloud = leica::mergedCloud(data, *origin);
  } else {
    if (!o.scan.empty())
      throw std::invalid_argument("--scan applies to a Leica export (.xml) only");
    if (ext == ".ply") {
      cloud = common::readPly(o.reference).vertices;
    } else if (ext == ".pcd") {
      cloud = common::readPcd(o.reference);
    } else {
      throw common::FormatError(o.reference + ": unknown reference format '" + ext +
                                "' (expected .ply, .pcd or a Leica export .xml)");
    }
    if (!origin->isZero()) {
      for (auto& p : cloud.points) p = (p.cast<double>() - *origin).cast<float>();
    }
  }
  if (cloud.countValid() == 0) {
    throw common::FormatError(o.reference + ": the cloud has no points" +
                              (cloud.empty() ? std::string() : " with finite coordinates"));
  }
  return cloud;
}

int run(const Options& o) {
  mesh::CompareConfig c;
  if (!o.crop.empty()) c.crop = mesh::parseBox(o.crop);
  c.thresholds = mesh::parseThresholds(o.thresholds);
  c.align = !o.no_align;
  c.threads = o.threads;
  c.max_distance = o.max_distance;
  c.histogram_bins = o.histogram_bins;
  c.histogram_max = o.histogram_max;
  c.region_margin = o.region_margin;
  c.alignment.coarse = !o.no_coarse;
  c.alignment.kernel = mesh::parseRobustKernel(o.kernel);
  c.alignment.max_points = o.max_points;
  c.alignment.max_iterations = o.max_iterations;
  c.alignment.threads = o.threads;
  if (!o.initial_transform.empty()) c.initial = mesh::parseTransform(o.initial_transform);
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  if (!o.reference_origin.empty()) {
    origin = mesh::parseVector3(o.reference_origin, "--reference-origin");
  }
  mesh::validateConfig(c);
  if (!o.write_distances.empty() && common::fileExtension(o.write_distances) != ".ply") {
    throw std::invalid_argument("--write-distances: " + o.write_distances + " must be a .ply file");
  }

  const common::TriangleMesh model = common::readPly(o.model);
  if (model.triangles.empty()) {
    throw common::FormatError(o.model + ": the mesh has no faces (" +
                              std::to_string(model.vertices.size()) + " vertices)");
  }
  try {
    model.validate();
  } catch (const common::FormatError& e) {
    throw common::FormatError(o.model + ": " + e.what());
  }
  const common::PointCloud reference = readReference(o, &origin, !o.reference_origin.empty());
  std::printf("model: %s, %zu triangles\nreference: %s, %zu points\n", o.model.c_str(),
              model.triangles.size(), o.reference.c_str(), reference.size());
  if (!origin.isZero()) {
    std::printf("reference origin (subtracted in double): %.4f %.4f %.4f\n", origin.x(), origin.y(),
                origin.z());
  }
  std::fflush(stdout);

  std::unique_ptr<common::ProgressReporter> reporter;
  std::string stage;
  const mesh::CompareProgress progress = [&](const std::string& name, size_t done, size_t total) {
    if (name != stage) {
      if (reporter) reporter->finish();
      reporter = std::make_unique<common::ProgressReporter>(name, total);
      stage = name;
    }
    reporter->update(done);
  };
  const mesh::CompareResult r = mesh::compareModels(model, reference, c, progress);
  if (reporter) reporter->finish();

  std::fputs(mesh::formatAlignment(r).c_str(), stdout);
  std::printf("model_T_reference (reference after the origin shift -> model):\n%s",
              mesh::formatTransform(r.model_T_reference).c_str());
  const Eigen::Isometry3d full = r.model_T_reference * Eigen::Translation3d(-origin);
  if (!origin.isZero()) {
    std::printf("model_T_reference_file (reference file coordinates -> model):\n%s",
                mesh::formatTransform(full).c_str());
  }
  const Eigen::AlignedBox3d& b = r.region;
  std::printf(
      "region compared: [%.3f %.3f %.3f] - [%.3f %.3f %.3f], %zu of %zu reference points, "
      "%zu of %zu triangles\n",
      b.min().x(), b.min().y(), b.min().z(), b.max().x(), b.max().y(), b.max().z(),
      r.reference.size(), r.reference_points, r.compared_triangles, r.model_triangles);
  std::printf("distances: %.2f s\n\n", r.distance_seconds);
  std::fputs(mesh::formatTable(r.stats).c_str(), stdout);
  std::printf("\nmedian %.4f m, RMS %.4f m, max %.4f m over all %zu measured points\n\n",
              r.stats.all.median, r.stats.all.rms, r.stats.all.max, r.stats.measured);
  std::printf("histogram of the distances:\n%s", mesh::formatHistogram(r.stats.histogram).c_str());

  if (!o.json.empty()) {
    common::JsonObject j = mesh::toJson(r);
    j.add("model", o.model)
        .add("reference", o.reference)
        .add("reference_origin", std::vector<double>{origin.x(), origin.y(), origin.z()})
        .add("model_T_reference_file", mesh::toJson(full));
    const std::string text = j.dump();
    common::writeFileAtomically(
        o.json, [&](std::ostream& out) { out << text << "\n"; }, false);
    std::printf("compare_models: wrote %s\n", o.json.c_str());
  }
  if (!o.write_distances.empty()) {
    common::writePly(o.write_distances, mesh::withDistances(r.reference, r.distances));
    std::printf("compare_models: wrote %s\n", o.write_distances.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{
      "Compares a model mesh with a reference cloud: crops both to the region they share (and "
      "--crop), aligns the reference to the model (robust point-to-plane ICP; a coarse step "
      "handles a large first offset), measures the exact distance of every reference point to "
      "the mesh and prints, per outlier threshold, the points kept (distance <= threshold), "
      "the average distance and the population standard deviation, with median, RMS and a "
      "histogram.\n\n"
      "Getting a Leica export into the model's frame: its points are survey grid coordinates "
      "(large east/north values). They are read in double precision and --reference-origin "
      "E,N,H is subtracted before anything is rounded to float (default: the first setup's "
      "instrument origin). If the model frame's origin in grid coordinates is known, give it "
      "as --reference-origin (and the rotation, if any, as --initial-transform): for a "
      "simulated survey it is leica_grid_origin_of_earth plus the translation of "
      "earth_T_hull_at_rest from ground_truth/extrinsics.json, and --no-align then compares "
      "without any fitting. Otherwise the alignment's coarse step (centroid match, then "
      "rotations about z) finds the remaining offset; the transform found is printed both "
      "from the shifted reference and from the file's grid coordinates (the latter multiplies "
      "any rotation residual by the grid offset: to move points, subtract the origin first)."};
  app.add_option("--model", o.model, "model mesh (.ply with faces)")->required();
  app.add_option("--reference", o.reference,
                 "reference: PLY cloud or mesh (vertices are used), PCD cloud, or Leica XML "
                 "export (.xml, SDB scans beside it)")
      ->required();
  app.add_option("--crop", o.crop,
                 "xmin,ymin,zmin,xmax,ymax,zmax: compare only inside this box (model frame, m)");
  app.add_option("--thresholds", o.thresholds, "outlier thresholds (m), comma separated")
      ->capture_default_str();
  app.add_flag("--no-align", o.no_align,
               "no ICP: the reference is already in the model's frame (after --reference-origin "
               "and --initial-transform)");
  app.add_flag("--no-coarse", o.no_coarse, "ICP without the coarse step");
  app.add_option("--json", o.json, "write the transform and statistics as JSON");
  app.add_option("--write-distances", o.write_distances,
                 "write the compared reference points (model frame) with a 'distance' scalar "
                 "field (.ply, for CloudCompare or MeshLab; NaN where not measured)");
  app.add_option("--reference-origin", o.reference_origin,
                 "E,N,H (or x,y,z) subtracted from the reference coordinates in double "
                 "precision; a Leica export defaults to its first setup's origin");
  app.add_option("--initial-transform", o.initial_transform,
                 "model_T_reference to start from, applied after the origin shift: "
                 "x,y,z,roll,pitch,yaw (m, degrees) or 16 numbers of a row-major 4x4 matrix");
  app.add_option("--scan", o.scan, "Leica export: use only this scan");
  app.add_option("--threads", o.threads, "worker threads (0: one per core)")->capture_default_str();
  app.add_option("--max-distance", o.max_distance,
                 "distances beyond this (m) are not measured (faster; counted as not measured)");
  app.add_option("--histogram-bins", o.histogram_bins, "bins of the histogram")
      ->capture_default_str();
  app.add_option("--histogram-max", o.histogram_max,
                 "end of the histogram (m; 0: the 99th percentile of the distances, at most the "
                 "largest threshold)")
      ->capture_default_str();
  app.add_option("--region-margin", o.region_margin,
                 "the shared region is the overlap of the two bounding boxes grown by this (m)")
      ->capture_default_str();
  app.add_option("--max-points", o.max_points, "points per ICP level")->capture_default_str();
  app.add_option("--max-iterations", o.max_iterations, "ICP iterations per level")
      ->capture_default_str();
  app.add_option("--kernel", o.kernel, "ICP robust kernel: cauchy or huber")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "compare_models: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "compare_models: %s\n", e.what());
    return 1;
  }
}
