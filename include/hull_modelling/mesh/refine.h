#pragma once

// Automatic refinement of a marching-cubes mesh (tsdf::MeshIntegrator output):
//   0. repair: drop invalid, degenerate and duplicate triangles, keep at most one
//      triangle per directed edge, split vertices where separate fans meet, so the
//      mesh is an oriented manifold surface with borders;
//   1. remove isolated parts (small connected components);
//   2. close holes whose border is at most max_hole_perimeter long (CGAL Polygon
//      Mesh Processing: triangulate, refine, fair); larger openings, such as the
//      outer border of an open hull surface, stay open;
//   3. smooth without shrinking (Taubin lambda/mu or bilateral normal filtering);
//   4. colour the vertices.
// Every step but the repair can be switched off. Vertex attributes (colours,
// intensity, ...) follow their vertices; a vertex added by hole filling copies
// the attributes of the nearest vertex of the hole's border; normals, when the
// input has them, are recomputed from the triangles (area-weighted, along the
// triangles' counter-clockwise winding).

#include <cstddef>
#include <string>
#include <vector>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/mesh/colour.h"

namespace hull_modelling {
namespace mesh {

enum class SmoothingMethod { kNone, kTaubin, kBilateral };
enum class ColourMode {
  kKeep,       ///< leave the vertex colours as they are (or absent)
  kHeight,     ///< colour map over z in the mesh frame
  kDistance,   ///< colour map over the distance to a reference mesh or cloud
  kIntensity,  ///< colour map over the vertices' intensity attribute
  kUniform,    ///< one colour
};

/// "none", "taubin" or "bilateral"; throws std::invalid_argument naming the choices.
SmoothingMethod parseSmoothingMethod(const std::string& name);
std::string toString(SmoothingMethod method);
/// "keep", "height", "distance", "intensity" or "uniform"; throws std::invalid_argument.
ColourMode parseColourMode(const std::string& name);
std::string toString(ColourMode mode);

/// Parameters of the refinement. The field names are the ROS parameter names
/// (config/*.yaml) and, with '-' for '_', the options of the tools.
struct RefineConfig {
  // 1. Isolated parts. The component of largest area is always kept; another is
  // removed when its area is below min_component_area_fraction of the largest's
  // or it has fewer than min_component_triangles triangles.
  bool remove_small_components = true;
  double min_component_area_fraction = 0.01;
  int min_component_triangles = 200;

  // 2. Holes: border loops up to this length (m) are filled with triangles wound
  // like their neighbours; fair_holes bends the patch to continue the surface
  // around it (else it is a refined flat-ish triangulation). A loop enclosing
  // half its part's area or more (the outline of a small open patch) stays open.
  bool fill_holes = true;
  double max_hole_perimeter = 2.0;
  bool fair_holes = true;

  // 3. Smoothing. Taubin: each iteration is a step of lambda (> 0) and one of mu
  // (< -lambda) with the uniform umbrella operator; border vertices move along
  // the border when smooth_border, else stay fixed. Bilateral: smoothing_iterations
  // passes of bilateral filtering of the face normals (sigma_s: the mean distance
  // of adjacent face centroids times bilateral_sigma_spatial; sigma_r:
  // bilateral_sigma_normal), then bilateral_vertex_iterations passes moving the
  // vertices to fit the filtered normals.
  SmoothingMethod smoothing = SmoothingMethod::kTaubin;
  int smoothing_iterations = 10;
  double taubin_lambda = 0.5;
  double taubin_mu = -0.53;
  bool smooth_border = true;
  double bilateral_sigma_normal = 0.35;
  double bilateral_sigma_spatial = 1.0;
  int bilateral_vertex_iterations = 10;

  // 4. Colour. The colour map spans [color_min, color_max] (m for height and
  // distance); when color_min >= color_max it spans the values' min..max.
  ColourMode color_mode = ColourMode::kKeep;
  ColourMap color_map = ColourMap::kViridis;
  double color_min = 0.0;
  double color_max = 0.0;
  common::Rgb uniform_color{190, 190, 190};
  /// kDistance: the reference (PLY mesh, or PLY/PCD cloud) loaded when none is given.
  std::string color_reference;
};

/// What the refinement changed.
struct RefineReport {
  size_t input_vertices = 0, input_triangles = 0;
  size_t output_vertices = 0, output_triangles = 0;

  // 0. Repair.
  size_t invalid_triangles_removed = 0;       ///< a repeated vertex or a non-finite vertex
  size_t duplicate_triangles_removed = 0;     ///< the same three vertices as an earlier one
  size_t non_manifold_triangles_removed = 0;  ///< a directed edge already used by another
  size_t non_manifold_vertices_split = 0;     ///< vertex copies added to separate fans
  size_t unreferenced_vertices_removed = 0;

  // 1. Components (ran_components: the step ran).
  bool ran_components = false;
  size_t components_kept = 0, components_removed = 0;
  size_t component_triangles_removed = 0;
  double component_area_removed = 0.0;  ///< m^2

  // 2. Holes (ran_hole_filling: the step ran).
  bool ran_hole_filling = false;
  size_t holes_filled = 0;
  size_t hole_triangles_added = 0, hole_vertices_added = 0;
  size_t holes_not_faired = 0;               ///< filled, but the fairing found no solution
  std::vector<double> open_hole_perimeters;  ///< m, of the borders left open, longest first

  // 3. Smoothing.
  SmoothingMethod smoothing = SmoothingMethod::kNone;
  int smoothing_iterations = 0;
  double mean_displacement = 0.0, max_displacement = 0.0;  ///< m, of the vertices

  // 4. Colour.
  ColourMode color_mode = ColourMode::kKeep;
  double color_min = 0.0, color_max = 0.0;  ///< the range the colour map spanned

  double seconds = 0.0;  ///< total time of refineMesh()
  /// Time of each step (s): repair with the conversion to and from the
  /// half-edge mesh, components, holes, smoothing with normals, colour.
  double repair_seconds = 0.0, components_seconds = 0.0, holes_seconds = 0.0,
         smoothing_seconds = 0.0, colour_seconds = 0.0;

  size_t nonManifoldRepairs() const {
    return invalid_triangles_removed + duplicate_triangles_removed +
           non_manifold_triangles_removed + non_manifold_vertices_split;
  }
  size_t holesLeftOpen() const { return open_hole_perimeters.size(); }
};

/// The report as a few human-readable lines (one per step, each ending in '\n').
std::string formatRefineReport(const RefineReport& report);

/// Runs the repair and every enabled step, in order. `reference` is used for
/// ColourMode::kDistance (else config.color_reference is loaded). The input is
/// not modified. Throws std::invalid_argument for a mesh without valid triangles or a
/// bad configuration (with the field's name), common::FormatError for a triangle
/// referring to a missing vertex, IoError/FormatError from loading the reference.
/// show_progress draws the steps on stderr (common::ProgressReporter).
common::TriangleMesh refineMesh(const common::TriangleMesh& mesh, const RefineConfig& config,
                                RefineReport* report = nullptr,
                                const DistanceReference* reference = nullptr,
                                bool show_progress = false);

/// Throws std::invalid_argument naming the first field out of range.
void validateConfig(const RefineConfig& config);

// The steps one by one. Each takes any triangle mesh (repairing it first when
// the step needs a manifold surface) and adds its counts to `report`.

/// Step 0: the repaired mesh (see the top of this file), without unreferenced vertices.
common::TriangleMesh repairMesh(const common::TriangleMesh& mesh, RefineReport* report = nullptr);
/// Step 1 (uses remove_small_components' thresholds, ignores the switch).
common::TriangleMesh removeSmallComponents(const common::TriangleMesh& mesh,
                                           const RefineConfig& config,
                                           RefineReport* report = nullptr);
/// Step 2 (uses max_hole_perimeter and fair_holes, ignores the switch).
common::TriangleMesh fillHoles(const common::TriangleMesh& mesh, const RefineConfig& config,
                               RefineReport* report = nullptr);
/// Step 3: vertices moved, triangles unchanged; normals recomputed when present.
/// The vertices of the triangles must be finite (repairMesh drops the others).
common::TriangleMesh smoothMesh(const common::TriangleMesh& mesh, const RefineConfig& config,
                                RefineReport* report = nullptr);
/// Step 4: sets the vertex colours by config.color_mode (kKeep leaves them).
/// Throws std::invalid_argument for kIntensity without an intensity attribute
/// or kDistance without a reference.
void colourMesh(common::TriangleMesh* mesh, const RefineConfig& config,
                const DistanceReference* reference = nullptr, RefineReport* report = nullptr);

/// Area-weighted vertex normals from the triangles' winding (zero for a vertex
/// of no triangle of positive area).
void computeVertexNormals(common::TriangleMesh* mesh);

/// Border loops of a mesh (edges used by one triangle), each as the length of the loop (m).
std::vector<double> borderLoopLengths(const common::TriangleMesh& mesh);

}  // namespace mesh
}  // namespace hull_modelling
