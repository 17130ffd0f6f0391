#pragma once

// The command-line options of the mesh refinement, shared by refine_mesh and
// offline_model: every mesh::RefineConfig field, named as the field with '-'.

#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "hull_modelling/mesh/refine.h"

namespace hull_modelling {
namespace tools {

struct RefineOptions {
  mesh::RefineConfig config;
  std::string smoothing = mesh::toString(mesh::RefineConfig().smoothing);
  std::string color_mode = mesh::toString(mesh::RefineConfig().color_mode);
  std::string color_map = mesh::toString(mesh::RefineConfig().color_map);
  std::vector<int> uniform_color;

  /// The configuration with the named choices parsed; throws
  /// std::invalid_argument naming the bad option or field.
  mesh::RefineConfig finish() const {
    mesh::RefineConfig c = config;
    c.smoothing = mesh::parseSmoothingMethod(smoothing);
    c.color_mode = mesh::parseColourMode(color_mode);
    c.color_map = mesh::parseColourMap(color_map);
    if (!uniform_color.empty()) {
      for (int v : uniform_color) {
        if (v < 0 || v > 255) throw std::invalid_argument("--uniform-color: values must be 0..255");
      }
      c.uniform_color = common::Rgb{static_cast<uint8_t>(uniform_color[0]),
                                    static_cast<uint8_t>(uniform_color[1]),
                                    static_cast<uint8_t>(uniform_color[2])};
    }
    mesh::validateConfig(c);
    return c;
  }
};

inline void addRefineOptions(CLI::App& app, RefineOptions* o) {
  mesh::RefineConfig& c = o->config;
  app.add_flag("--remove-small-components,!--no-remove-small-components", c.remove_small_components,
               "remove isolated parts (default: on)");
  app.add_option("--min-component-area-fraction", c.min_component_area_fraction,
                 "remove a part whose area is below this fraction of the largest part's")
      ->capture_default_str();
  app.add_option("--min-component-triangles", c.min_component_triangles,
                 "remove a part with fewer triangles")
      ->capture_default_str();
  app.add_flag("--fill-holes,!--no-fill-holes", c.fill_holes, "close small holes (default: on)");
  app.add_option("--max-hole-perimeter", c.max_hole_perimeter,
                 "close border loops up to this length (m); longer ones stay open")
      ->capture_default_str();
  app.add_flag("--fair-holes,!--no-fair-holes", c.fair_holes,
               "bend hole patches to continue the surface (default: on)");
  app.add_option("--smoothing", o->smoothing, "none, taubin or bilateral")->capture_default_str();
  app.add_option("--smoothing-iterations", c.smoothing_iterations,
                 "Taubin iterations (lambda + mu steps) or bilateral normal-filter passes")
      ->capture_default_str();
  app.add_option("--taubin-lambda", c.taubin_lambda, "Taubin shrinking step (0, 1)")
      ->capture_default_str();
  app.add_option("--taubin-mu", c.taubin_mu, "Taubin inflating step (-1, -lambda)")
      ->capture_default_str();
  app.add_flag("--smooth-border,!--no-smooth-border", c.smooth_border,
               "Taubin: move border vertices along the border, else keep them fixed (default: on)");
  app.add_option("--bilateral-sigma-normal", c.bilateral_sigma_normal,
                 "bilateral: normal-difference scale")
      ->capture_default_str();
  app.add_option("--bilateral-sigma-spatial", c.bilateral_sigma_spatial,
                 "bilateral: spatial scale in mean face spacings")
      ->capture_default_str();
  app.add_option("--bilateral-vertex-iterations", c.bilateral_vertex_iterations,
                 "bilateral: vertex update passes")
      ->capture_default_str();
  app.add_option("--color-mode", o->color_mode, "keep, height, distance, intensity or uniform")
      ->capture_default_str();
  app.add_option("--color-map", o->color_map, "viridis, turbo or grey")->capture_default_str();
  app.add_option("--color-min", c.color_min,
                 "value at the start of the colour map (min >= max: the values' range)")
      ->capture_default_str();
  app.add_option("--color-max", c.color_max, "value at the end of the colour map")
      ->capture_default_str();
  app.add_option("--uniform-color", o->uniform_color, "R,G,B (0..255) for --color-mode uniform")
      ->delimiter(',')
      ->expected(3);
  app.add_option("--reference,--color-reference", c.color_reference,
                 "reference for --color-mode distance: PLY mesh, or PLY/PCD cloud");
}

}  // namespace tools
}  // namespace hull_modelling
