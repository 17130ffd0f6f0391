// refine_mesh IN.ply OUT.ply [options]
//
// Cleans a marching-cubes mesh: removes isolated parts, closes small holes,
// smooths without shrinking and colours the vertices (mesh::refineMesh). IN is
// only read; OUT is written atomically as PLY with the vertex colours.

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/file_path.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/mesh/refine.h"
#include "refine_options.h"

using namespace hull_modelling;

namespace {

struct Options {
  std::string in;
  std::string out;
  bool ascii = false;
  tools::RefineOptions refine;
};

bool samePath(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

int run(Options& o) {
  const mesh::RefineConfig c = o.refine.finish();
  if (common::fileExtension(o.out) != ".ply") {
    throw common::FormatError(o.out + ": the refined mesh is written as PLY (expected .ply)");
  }
  if (samePath(o.in, o.out)) {
    throw std::invalid_argument("OUT is the input file " + o.in +
                                "; the input is never overwritten");
  }
  const common::TriangleMesh input = common::readPly(o.in);
  if (input.triangles.empty()) {
    throw common::FormatError(o.in + ": the mesh has no faces (" +
                              std::to_string(input.vertices.size()) + " vertices)");
  }
  std::unique_ptr<mesh::DistanceReference> reference;
  if (c.color_mode == mesh::ColourMode::kDistance) {
    if (c.color_reference.empty()) {
      throw std::invalid_argument("--color-mode distance needs --reference FILE");
    }
    reference =
        std::make_unique<mesh::DistanceReference>(mesh::DistanceReference::load(c.color_reference));
  }
  mesh::RefineReport report;
  common::TriangleMesh refined;
  try {
    refined = mesh::refineMesh(input, c, &report, reference.get(), true);
  } catch (const common::FormatError& e) {
    throw common::FormatError(o.in + ": " + e.what());
  }
  common::writePly(o.out, refined,
                   o.ascii ? common::PlyFormat::kAscii : common::PlyFormat::kBinaryLittleEndian);
  std::fputs(mesh::formatRefineReport(report).c_str(), stdout);
  std::printf("refine_mesh: wrote %s\n", o.out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{
      "Refines a marching-cubes mesh: removes isolated parts, closes small holes, smooths "
      "without shrinking and colours the vertices. IN is never modified."};
  app.add_option("in", o.in, "input mesh (.ply)")->required();
  app.add_option("out", o.out, "refined mesh to write (.ply, not IN)")->required();

  tools::addRefineOptions(app, &o.refine);
  app.add_flag("--ascii", o.ascii, "write ASCII PLY (default binary little endian)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "refine_mesh: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "refine_mesh: %s\n", e.what());
    return 1;
  }
}
