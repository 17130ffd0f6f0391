// Speed of the ESDF on a simulated MAV hull survey: every 64x1024 sweep is
// deskewed with the ground-truth poses and integrated into a TSDF with free-space
// carving (what a planner needs), and the ESDF (3 m max distance) is updated
// incrementally once a second (every 10 sweeps: the rate it runs at beside the
// 10 Hz integration); a full recomputation of the final map is timed too, and
// compared voxel by voxel with the incremental result: against the TSDF as it is
// (the band values the incremental ESDF kept within site_tolerance_voxels make
// the difference; none with a tolerance of 0) and against the TSDF with those
// kept band values (the same field to the bit).
//   targets (CPU time of the one thread that runs the ESDF; wall time printed
//   beside it): full update (~generate_esdf) < 3 s at 0.15 m and < 8 s at 0.10 m.
//   The 1 Hz incremental update is printed for information; the aim is a median
//   < 500 ms at 0.15 m and 0.10 m voxels (half of one core, the other half and
//   core left to the 10 Hz integration).
// Usage: bench_esdf [SECONDS [VOXEL [TOLERANCE [FRACTION]]]]  (simulated survey
// length, default 20; one voxel size of the two, m; site_tolerance_voxels and
// full_update_fraction, default the EsdfConfig defaults; a negative value keeps
// the default)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include <Eigen/Core>
#include "bench_support.h"

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/tsdf/deskew.h"
#include "hull_modelling/tsdf/esdf.h"
#include "hull_modelling/tsdf/integrator.h"
#include "hull_modelling/tsdf/layer.h"
#include "survey_recorder.h"

using namespace hull_modelling;

namespace {

double millis(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// CPU time of the calling thread, ms: the ESDF update runs on one thread, and on
// a shared machine its wall time says more about the other processes.
double threadCpuMs() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 20.0;
  const float only_voxel = argc > 2 ? static_cast<float>(std::atof(argv[2])) : 0.0f;
  const float tolerance = argc > 3 ? static_cast<float>(std::atof(argv[3])) : -1.0f;
  const float fraction = argc > 4 ? static_cast<float>(std::atof(argv[4])) : -1.0f;
  const bench::RecordedHullSurvey survey(duration);
  const bench::SurveyRecorder& rec = survey.rec;
  const tsdf::SensorPoseFunction& hull_T_sensor = survey.hull_T_sensor;

  struct Case {
    float voxel;
    double target_full_ms;
  };
  bool all_met = true;
  for (const Case& c : {Case{0.15f, 3000.0}, Case{0.10f, 8000.0}}) {
    if (only_voxel > 0.0f && std::abs(c.voxel - only_voxel) > 1e-4f) continue;
    tsdf::IntegratorConfig ic = tsdf::IntegratorConfig::forLidar();  // as the node
    ic.carve_free_space = true;
    tsdf::EsdfConfig ec;  // defaults: 3 m, band of 1 voxel
    if (tolerance >= 0.0f) ec.site_tolerance_voxels = tolerance;
    if (fraction >= 0.0f) ec.full_update_fraction = fraction;
    tsdf::TsdfLayer layer(c.voxel, 16);
    tsdf::TsdfIntegrator integrator(&layer, ic);
    tsdf::EsdfLayer esdf(layer);
    tsdf::EsdfIntegrator esdf_integrator(&layer, &esdf, ec);
    std::vector<double> per_second, per_second_wall, integration;
    double changed_blocks = 0.0, changed_voxels = 0.0, raised = 0.0, pops = 0.0, pulls = 0.0;
    size_t integrated = 0;
    for (const common::PointCloud& sweep : rec.sweeps) {
      tsdf::IntegrationStats s;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        s = integrator.integrateSweep(sweep, hull_T_sensor);
      } catch (const common::Error& e) {
        std::printf("sweep at %.3f skipped: %s\n", sweep.stamp, e.what());
        continue;
      }
      if (s.integrated == 0) continue;
      integration.push_back(millis(t0));
      if (++integrated % 10 != 0) continue;
      const auto t1 = std::chrono::steady_clock::now();
      const double c1 = threadCpuMs();
      const tsdf::EsdfUpdateStats es = esdf_integrator.updateFromTsdf();
      per_second.push_back(threadCpuMs() - c1);
      per_second_wall.push_back(millis(t1));
      changed_blocks += es.tsdf_blocks;
      changed_voxels += es.changed_voxels;
      raised += es.raised_voxels;
      pops += es.pops;
      pulls += es.pulls;
    }
    char name[64];
    std::snprintf(name, sizeof name, "esdf.voxel_%03.0fmm.", c.voxel * 1000.0f);
    const std::string p = name;
    const double updates = std::max<double>(1.0, per_second.size());
    bench::info(p + "sweeps_integrated", static_cast<double>(integration.size()), "sweeps");
    bench::info(p + "carving_integration_median_ms", common::percentile(integration, 0.5), "ms");
    bench::info(p + "updates_1hz", static_cast<double>(per_second.size()), "updates");
    bench::info(p + "changed_blocks_per_update", changed_blocks / updates, "blocks");
    bench::info(p + "changed_voxels_per_update", changed_voxels / updates, "voxels");
    bench::info(p + "raised_voxels_per_update", raised / updates, "voxels");
    bench::info(p + "wavefront_steps_per_update", pops / updates, "steps");
    bench::info(p + "reevaluations_per_update", pulls / updates, "voxels");
    bench::info(p + "update_1hz_median_ms",
                per_second.empty() ? 1e9 : common::percentile(per_second, 0.5), "ms");
    bench::info(p + "update_1hz_max_ms", common::percentile(per_second, 1.0), "ms");
    bench::info(p + "update_1hz_median_wall_ms", common::percentile(per_second_wall, 0.5), "ms");
    // The incremental result (brought up to the last sweep) against the full
    // recomputation of the same map, voxel by voxel.
    esdf_integrator.updateFromTsdf();
    struct Kept {
      float distance;
      Eigen::Matrix<int16_t, 3, 1> parent;
      bool observed, fixed, has_parent;
    };
    std::vector<Kept> incremental;
    for (const tsdf::Index3& b : esdf.blockIndices()) {
      for (const tsdf::EsdfVoxel& v : esdf.block(b)->voxels()) {
        incremental.push_back({v.distance, v.parent, v.observed, v.fixed, v.has_parent});
      }
    }
    struct Difference {
      size_t known = 0, state = 0, over = 0, other_bits = 0;
      double max = 0.0;
    };
    // state: known, in the band or with a site within reach in one only; over:
    // distances apart by more than 0.1 voxels; other_bits: any other difference.
    const auto compare = [&]() {
      Difference d;
      size_t i = 0;
      for (const tsdf::Index3& b : esdf.blockIndices()) {
        for (const tsdf::EsdfVoxel& v : esdf.block(b)->voxels()) {
          if (i >= incremental.size()) return d;
          const Kept& k = incremental[i++];
          if (k.observed != v.observed ||
              (k.observed && (k.fixed != v.fixed || k.has_parent != v.has_parent))) {
            ++d.state;
          }
          if (!k.observed || !v.observed) continue;
          ++d.known;
          const double e = std::abs(k.distance - v.distance);
          d.max = std::max(d.max, e);
          if (e > 0.1 * c.voxel) {
            ++d.over;
          } else if (k.distance != v.distance || k.parent != v.parent) {
            ++d.other_bits;
          }
        }
      }
      return d;
    };
    const auto t3 = std::chrono::steady_clock::now();
    const double c3 = threadCpuMs();
    const tsdf::EsdfUpdateStats full = esdf_integrator.updateFromTsdf(false);
    const double full_ms = threadCpuMs() - c3;
    bench::info(p + "full_update_wall_ms", millis(t3), "ms");
    const bool met_full =
        bench::report(p + "full_update_ms", full_ms, "ms", c.target_full_ms, false);
    bench::info(p + "full_update_wavefront_steps", static_cast<double>(full.pops), "steps");
    // Against the full recomputation from the TSDF as it is now: the band values
    // the incremental ESDF kept (within site_tolerance_voxels) are the difference.
    const Difference fresh = compare();
    const double known = std::max<double>(1.0, fresh.known);
    bench::info(p + "incremental_vs_full_known_voxels", static_cast<double>(fresh.known), "voxels");
    bench::info(p + "incremental_vs_full_differing_over_0.1_voxel",
                100.0 * (fresh.state + fresh.over) / known, "%");
    bench::info(p + "incremental_vs_full_state_differing", static_cast<double>(fresh.state),
                "voxels");
    bench::info(p + "incremental_vs_full_other_bits", static_cast<double>(fresh.other_bits),
                "voxels");
    bench::info(p + "incremental_vs_full_max_difference", fresh.max, "m");
    // Against the full recomputation from the TSDF with the band values the
    // incremental ESDF kept: the same field to the bit.
    if (ec.site_tolerance_voxels > 0.0f) {
      size_t i = 0;
      for (const tsdf::Index3& b : esdf.blockIndices()) {
        std::vector<tsdf::TsdfVoxel>& voxels = layer.block(b)->voxels();
        for (tsdf::TsdfVoxel& t : voxels) {
          if (i < incremental.size() && incremental[i].fixed) t.distance = incremental[i].distance;
          ++i;
        }
      }
      esdf_integrator.updateFromTsdf(false);
      const Difference kept = compare();
      bench::info(p + "incremental_vs_full_of_kept_band_differing",
                  static_cast<double>(kept.state + kept.over + kept.other_bits), "voxels");
    }
    bench::info(p + "blocks", static_cast<double>(esdf.blockCount()), "blocks");
    bench::info(p + "memory_mb", esdf.memoryBytes() / 1e6, "MB");
    all_met = all_met && met_full;
  }
  return all_met ? 0 : 1;
}
