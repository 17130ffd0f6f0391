// Speed and precision of the sonar mapping pipeline (detection, placement and
// map update: SonarMapper::process) on one core, on simulated pings of a flat
// steel wall 1.5 m ahead seen with a 5-degree tilt, against the naive approach
// (every pixel above a global threshold turned into a point).
//   targets: at least 2000 pings/s for 256 beams x 700 range bins of uint8 and
//            500 pings/s for 512 beams x 1000 bins of float32.
// The rate is the median over 7 batches of 100 pings, in the thread's CPU
// time. Also reported: the share of the points within 0.05 m and 0.20 m of the
// wall, ours and the naive baseline's.
// Accuracy on the simulated AUV missions, whole (the hull, seeds 1 and 2, two
// passes 1 m off its starboard side along the normal, 1.5 and 3 m deep, the
// sonar tilted to meet the shell square, 430 s; seeds 3 and 4 at 2 m; the storage
// tank, flooded to 16 m, seed 1, circling 1 m inside its wall, 667 s), along
// the true poses and tilt in `hull`; the hull with the sonar kept level is
// reported without targets:
//   targets: of our returns, 90 % within 0.05 m of the true surface where it is
//            square to the sonar's zero-elevation plane (its normal within 6
//            degrees of that plane) and 95 % within 0.20 m overall; of the
//            occupied voxels, 95 % within one voxel of the true surface
//            (precision); of the true surface in the swath (the zero-elevation
//            ray of every beam, on a 5 cm grid), 90 % within one voxel of an
//            occupied voxel centre (completeness). The naive baseline's rows
//            beside ours.
// Usage: bench_sonar [SECONDS [CASE]]  (survey length, default 0: the whole
// missions; CASE: only the cases whose names hold it, e.g. hull_2m)

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unordered_set>
#include <vector>

#include "hull_modelling/common/cell_key.h"
#include "hull_modelling/common/trajectory.h"

#include "bench_support.h"
#include "hull_modelling/mesh/closest_point.h"
#include "hull_modelling/sim/auv_recording.h"
#include "hull_modelling/sim/basic_worlds.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sim/sonar_ping.h"
#include "hull_modelling/sim/survey.h"
#include "hull_modelling/sonar/sonar_mapper.h"

using namespace hull_modelling;

namespace {

// The naive baseline's global threshold: our detector's intensity gate.
const float kNaiveThreshold = sonar::DetectorConfig().min_intensity;

// Shares of points within 0.05 and 0.20 m of the wall x = d.
std::pair<double, double> precision(const std::vector<Eigen::Vector3f>& points, double d) {
  size_t a = 0, b = 0;
  for (const Eigen::Vector3f& p : points) {
    a += std::abs(p.x() - d) <= 0.05;
    b += std::abs(p.x() - d) <= 0.20;
  }
  const double n = points.empty() ? 1.0 : static_cast<double>(points.size());
  return {a / n, b / n};
}

bool runCase(const std::string& name, int beams, int bins, sim::SonarDtype dtype, double target) {
  const double d = 1.5;
  const sim::World world = sim::wallWorld(d);
  const sim::RayCaster caster(world);
  sim::SonarConfig c;
  c.beam_count = beams;
  c.range_bins = bins;
  c.range_max = 5.0;
  c.dtype = dtype;
  const sim::SonarSimulator simulator(caster, c);
  // Looking along the world's x, tilted 5 degrees down.
  const Eigen::Isometry3d pose =
      sim::sonarPose(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, -std::tan(5.0 * M_PI / 180.0)),
                     Eigen::Vector3d::UnitZ());
  std::vector<sonar::Ping> pings;
  for (uint32_t k = 0; k < 8; ++k) pings.push_back(sim::toSonarPing(simulator.ping(pose, 1 + k)));

  sonar::SonarMapper mapper;
  std::vector<Eigen::Vector3f> ours;
  for (const sonar::Ping& ping : pings) {
    const sonar::PingResult r = mapper.process(ping, pose);
    ours.insert(ours.end(), r.points.begin(), r.points.end());
  }
  // The median rate in the thread's CPU time over 7 batches of 100 pings.
  std::vector<double> rates;
  for (int batch = 0; batch < 7; ++batch) {
    const double t0 = bench::threadSeconds();
    for (int i = 0; i < 100; ++i) mapper.process(pings[i % pings.size()], pose);
    rates.push_back(100.0 / (bench::threadSeconds() - t0));
  }
  std::sort(rates.begin(), rates.end());
  const std::string p = "sonar." + name + ".";
  const bool met = bench::report(p + "pings_per_second", rates[3], "pings/s", target, true);

  // The naive baseline: every pixel above a global threshold, at its beam and range.
  std::vector<Eigen::Vector3f> naive;
  const Eigen::Isometry3f t = pose.cast<float>();
  for (size_t k = 0; k < pings.size(); ++k) {
    const sonar::Ping& ping = pings[k];
    const std::vector<float> v = sonar::decodeIntensities(ping);
    for (size_t r = 0; r < ping.ranges.size(); ++r) {
      for (size_t b = 0; b < ping.beam_count; ++b) {
        if (v[r * ping.beam_count + b] <= kNaiveThreshold) continue;
        naive.push_back(t * (ping.beam_directions[b] * ping.ranges[r]));
      }
    }
  }
  const auto [o5, o20] = precision(ours, d);
  const auto [n5, n20] = precision(naive, d);
  bench::info(p + "points_per_ping", ours.size() / double(pings.size()), "points");
  bench::info(p + "within_0.05m", o5, "fraction");
  bench::info(p + "within_0.20m", o20, "fraction");
  bench::info(p + "naive.points_per_ping", naive.size() / double(pings.size()), "points");
  bench::info(p + "naive.within_0.05m", n5, "fraction");
  bench::info(p + "naive.within_0.20m", n20, "fraction");
  return met;
}

struct MapScores {
  double precision = 0.0, completeness = 0.0;
};

// Voxel precision against the truth, completeness against the swath points.
MapScores scoreMap(const sonar::InspectionMap& map, const mesh::ClosestPointQuery& truth,
                   const std::vector<Eigen::Vector3f>& swath) {
  const double res = map.config().resolution;
  const std::vector<sonar::OccupiedVoxel> voxels = map.occupiedVoxels();
  std::unordered_set<uint64_t> occupied;
  size_t near = 0;
  for (const sonar::OccupiedVoxel& v : voxels) {
    occupied.insert(common::cellKey(v.centre, res));
    near += truth.closest(v.centre.cast<double>(), res).found();
  }
  size_t covered = 0;
  for (const Eigen::Vector3f& p : swath) {
    bool found = false;
    for (int dx = -1; dx <= 1 && !found; ++dx) {
      for (int dy = -1; dy <= 1 && !found; ++dy) {
        for (int dz = -1; dz <= 1 && !found; ++dz) {
          const Eigen::Vector3f c =
              ((p / res).array().floor() + Eigen::Array3f(dx, dy, dz) + 0.5f).matrix() * res;
          found = occupied.count(common::cellKey(c, res)) && (c - p).norm() <= res;
        }
      }
    }
    covered += found;
  }
  MapScores s;
  s.precision = voxels.empty() ? 0.0 : double(near) / voxels.size();
  s.completeness = swath.empty() ? 0.0 : double(covered) / swath.size();
  return s;
}

// One AUV survey; `label` names its rows. Without targets its rows are information.
bool runSurvey(const std::string& label, sim::SurveyConfig config, bool targets = true) {
  const std::string p = "sonar." + label + ".";
  config.auv_camera_rate = 0.0;
  const sim::AuvRecording rec(config);
  const sim::World world = sim::makeWorld(rec.config());
  const mesh::ClosestPointQuery truth(world.structure.mesh);
  std::printf("%s: %zu pings over %.0f s\n", label.c_str(), rec.pings.size(),
              rec.pings.empty() ? 0.0 : rec.pings.back().first - rec.pings.front().first);

  sonar::SonarMapper ours;
  sonar::InspectionMap naive_map;
  size_t n = 0, near = 0, square = 0, square_near = 0, naive_n = 0, naive_near = 0;
  std::vector<Eigen::Vector3f> swath;
  std::unordered_set<uint64_t> swath_cells;
  for (const auto& [stamp, sim_ping] : rec.pings) {
    const std::optional<Eigen::Isometry3d> pose = rec.hullTSonar(stamp);
    if (!pose) continue;
    const Eigen::Isometry3d& hull_T_sonar = *pose;
    const sonar::Ping ping = sim::toSonarPing(sim_ping);
    const sonar::PingResult r = ours.process(ping, hull_T_sonar);
    const Eigen::Vector3d up = hull_T_sonar.linear().col(0);  // the sonar's x
    for (const Eigen::Vector3f& q : r.points) {
      const mesh::ClosestPoint c = truth.closest(q.cast<double>(), 1.0);
      ++n;
      near += c.found() && c.distance <= 0.20;
      if (!c.found()) continue;
      const common::TriangleMesh& m = world.structure.mesh;
      const Eigen::Vector3i& t = m.triangles[c.triangle];
      const Eigen::Vector3d a = m.vertices.points[t[0]].cast<double>();
      const Eigen::Vector3d normal = (m.vertices.points[t[1]].cast<double>() - a)
                                         .cross(m.vertices.points[t[2]].cast<double>() - a)
                                         .normalized();
      if (std::abs(normal.dot(up)) <= std::sin(6.0 * M_PI / 180.0)) {
        ++square;
        square_near += c.distance <= 0.05;
      }
    }
    // The swath: each beam's true zero-elevation hit, on a 5 cm grid.
    for (const Eigen::Vector3f& t : sim_ping.true_point) {
      if (!t.allFinite()) continue;
      const Eigen::Vector3f w = (hull_T_sonar.cast<float>() * t);
      if (swath_cells.insert(common::cellKey(w, 0.05)).second) swath.push_back(w);
    }
    // The naive baseline: every pixel above the global threshold.
    const std::vector<float> v = sonar::decodeIntensities(ping);
    std::vector<Eigen::Vector3f> pts;
    for (size_t b = 0; b < ping.beam_count; ++b) {
      for (size_t k = 0; k < ping.ranges.size(); ++k) {
        if (ping.ranges[k] < 0.3f || v[k * ping.beam_count + b] <= kNaiveThreshold) continue;
        pts.push_back((hull_T_sonar * (ping.beam_directions[b] * ping.ranges[k]).cast<double>())
                          .cast<float>());
      }
    }
    for (const Eigen::Vector3f& q : pts) {
      const mesh::ClosestPoint c = truth.closest(q.cast<double>(), 0.20);
      ++naive_n;
      naive_near += c.found();
    }
    naive_map.add(pts);
  }
  bool met = true;
  const auto row = [&](const std::string& key, double value, const char* unit, double target) {
    if (targets) {
      met = bench::report(p + key, value, unit, target, true) && met;
    } else {
      bench::info(p + key, value, unit);
    }
  };
  row("returns_within_0.05m_where_square", square ? double(square_near) / square : 0.0, "fraction",
      0.90);
  row("returns_within_0.20m", n ? double(near) / n : 0.0, "fraction", 0.95);
  bench::info(p + "returns_where_square", static_cast<double>(square), "points");
  const MapScores s = scoreMap(ours.map(), truth, swath);
  row("voxel_precision", s.precision, "fraction", 0.95);
  row("voxel_completeness", s.completeness, "fraction", 0.90);
  bench::info(p + "occupied_voxels", static_cast<double>(ours.map().occupiedCount()), "voxels");
  bench::info(p + "coverage_m2", ours.map().coverageArea(), "m2");
  const MapScores b = scoreMap(naive_map, truth, swath);
  bench::info(p + "naive.points_within_0.20m", naive_n ? double(naive_near) / naive_n : 0.0,
              "fraction");
  bench::info(p + "naive.voxel_precision", b.precision, "fraction");
  bench::info(p + "naive.voxel_completeness", b.completeness, "fraction");
  return met;
}

}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 0.0;
  const std::string only = argc > 2 ? argv[2] : "";
  bool met = true;
  // Runs a case when its name holds `only`.
  const auto run = [&](const std::string& name, auto&& body) {
    if (name.find(only) != std::string::npos) met = body(name) && met;
  };
  run("uint8_256x700",
      [](const std::string& n) { return runCase(n, 256, 700, sim::SonarDtype::kUint8, 2000.0); });
  run("float32_512x1000",
      [](const std::string& n) { return runCase(n, 512, 1000, sim::SonarDtype::kFloat32, 500.0); });
  // Two seeds of the hull at the default standoff (1 m), two more at 2 m, and the
  // flooded tank's inner wall.
  sim::SurveyConfig c;
  c.duration = duration;
  c.world = "hull";
  for (const uint32_t seed : {1u, 2u}) {
    c.seed = seed;
    run("hull_seed" + std::to_string(seed), [&](const std::string& n) { return runSurvey(n, c); });
  }
  c.mission.auv_standoff = 2.0;
  for (const uint32_t seed : {3u, 4u}) {
    c.seed = seed;
    run("hull_2m_seed" + std::to_string(seed),
        [&](const std::string& n) { return runSurvey(n, c); });
  }
  // What the tilt unit is for: the sonar kept level meets the shell, which leans
  // out over the AUV, obliquely (information, no targets).
  c.seed = 1;
  c.mission.auv_standoff = 1.0;
  c.mission.auv_tilt_to_shell = false;
  run("hull_level_sonar_seed1", [&](const std::string& n) {
    runSurvey(n, c, false);
    return true;
  });
  c = sim::SurveyConfig();
  c.duration = duration;
  c.world = "tank";
  c.seed = 1;
  run("tank_seed1", [&](const std::string& n) { return runSurvey(n, c); });
  return met ? 0 : 1;
}
