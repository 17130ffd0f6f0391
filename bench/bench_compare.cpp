// Model comparison at field scale: 10 million reference points against a hull
// mesh of about 1 million triangles, alignment included (mesh::compareModels).
//
// The mesh is the simulated hull at a fine resolution; the reference is its
// surface sampled with 5 mm noise, moved by a known offset that the alignment
// must remove.

#include <cmath>
#include <cstdio>
#include <random>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/mesh/compare.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling;

int main() {
  sim::HullWorldConfig hc;
  hc.stations = 1000;
  hc.levels = 250;
  const sim::World world = sim::makeHullWorld(hc);
  const common::TriangleMesh& model = world.structure.mesh;

  const size_t n = 10000000;
  const double spacing = std::sqrt(world.structure.area() / (1.05 * n));
  common::PointCloud sample = sim::sampleSurface(world.structure, spacing, 3);
  sample.normals.clear();
  while (sample.size() < n) sample.points.push_back(sample.points[sample.size() % n]);
  sample.points.resize(n);
  sample.width = static_cast<uint32_t>(n);
  sample.height = 1;

  // The reference frame is off by 0.4 m and about a degree.
  Eigen::Isometry3d model_T_reference = Eigen::Isometry3d::Identity();
  model_T_reference.linear() = mesh::fromRollPitchYaw(0.01, -0.008, 0.015);
  model_T_reference.translation() = Eigen::Vector3d(0.3, -0.2, 0.15);
  const Eigen::Isometry3d reference_T_model = model_T_reference.inverse();
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.005);
  for (auto& p : sample.points) {
    p = (reference_T_model * (p.cast<double>() + Eigen::Vector3d(g(rng), g(rng), g(rng))))
            .cast<float>();
  }
  std::printf("model: %zu triangles, reference: %zu points\n", model.triangles.size(),
              sample.size());

  mesh::CompareConfig config;
  common::Stopwatch watch;
  const mesh::CompareResult r = mesh::compareModels(model, sample, config);
  const double total = watch.seconds();
  const double error = (r.model_T_reference.translation() - model_T_reference.translation()).norm();
  const double angle =
      Eigen::AngleAxisd(r.model_T_reference.linear().transpose() * model_T_reference.linear())
          .angle();
  std::printf("%s%s", mesh::formatAlignment(r).c_str(), mesh::formatTable(r.stats).c_str());

  bench::info("compare_align", r.align_seconds, "s");
  bench::info("compare_distances", r.distance_seconds, "s");
  bench::report("compare_alignment_translation_error", error, "m", 0.002, false);
  bench::report("compare_alignment_rotation_error", angle * 180.0 / M_PI, "deg", 0.01, false);
  bench::report("compare_mean_distance", r.stats.all.mean, "m", 0.006, false);
  const bool met = bench::report("compare_10M_1M", total, "s", 30.0, false);
  return met ? 0 : 1;
}
