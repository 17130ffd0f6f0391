// Speed and precision of the sonar mapping pipeline (detection, placement and
// map update: SonarMapper::process) on one core, on simulated pings of a flat
// steel wall 1.5 m ahead seen with a 5-degree tilt, against the naive approach
// (every pixel above a global threshold turned into a point).
//   targets: at least 2000 pings/s for 256 beams x 700 range bins of uint8 and
//            500 pings/s for 512 beams x 1000 bins of float32.
// The rate is the median over 7 batches of 100 pings. Also reported: the share
// of the points within 0.05 m and 0.20 m of the wall, ours and the naive
// baseline's.
// Usage: bench_sonar

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sonar/sonar_mapper.h"

using namespace hull_modelling;

namespace {

sim::World wall(double x) {
  sim::World w;
  w.name = "wall";
  auto& v = w.structure.mesh.vertices;
  const float d = static_cast<float>(x);
  for (const Eigen::Vector3f& p : {Eigen::Vector3f(d, -50, -50), Eigen::Vector3f(d, 50, -50),
                                   Eigen::Vector3f(d, 50, 50), Eigen::Vector3f(d, -50, 50)}) {
    v.push_back(p);
  }
  w.structure.mesh.triangles = {Eigen::Vector3i(0, 1, 2), Eigen::Vector3i(0, 2, 3)};
  w.structure.materials.assign(2, sim::Material::kHull);
  return w;
}

Eigen::Isometry3d sonarPose(double tilt) {
  // z forward along the world's x, tilted down; x up.
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d z = Eigen::Vector3d(1, 0, -std::tan(tilt)).normalized();
  const Eigen::Vector3d x = (Eigen::Vector3d::UnitZ() - z.z() * z).normalized();
  t.linear().col(0) = x;
  t.linear().col(1) = z.cross(x);
  t.linear().col(2) = z;
  return t;
}

sonar::Ping fromSim(const sim::SonarPing& s) {
  sonar::Ping p;
  p.beam_directions = s.beam_directions;
  p.ranges = s.ranges;
  p.beam_count = s.beam_count;
  p.dtype = static_cast<uint32_t>(s.dtype);
  p.is_bigendian = s.is_bigendian;
  p.data = s.data;
  return p;
}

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
  const sim::World world = wall(d);
  const sim::RayCaster caster(world);
  sim::SonarConfig c;
  c.beam_count = beams;
  c.range_bins = bins;
  c.range_max = 5.0;
  c.dtype = dtype;
  const sim::SonarSimulator simulator(caster, c);
  const Eigen::Isometry3d pose = sonarPose(5.0 * M_PI / 180.0);
  std::vector<sonar::Ping> pings;
  for (uint32_t k = 0; k < 8; ++k) pings.push_back(fromSim(simulator.ping(pose, 1 + k)));

  sonar::SonarMapper mapper;
  std::vector<Eigen::Vector3f> ours;
  for (const sonar::Ping& ping : pings) {
    const sonar::PingResult r = mapper.process(ping, pose);
    ours.insert(ours.end(), r.points.begin(), r.points.end());
  }
  // The median rate over 7 batches of 100 pings (a busy machine slows some).
  std::vector<double> rates;
  for (int batch = 0; batch < 7; ++batch) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 100; ++i) mapper.process(pings[i % pings.size()], pose);
    const auto t1 = std::chrono::steady_clock::now();
    rates.push_back(100.0 / std::chrono::duration<double>(t1 - t0).count());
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
        if (v[r * ping.beam_count + b] <= 80.0f) continue;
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

}  // namespace

int main() {
  bool met = runCase("uint8_256x700", 256, 700, sim::SonarDtype::kUint8, 2000.0);
  met = runCase("float32_512x1000", 512, 1000, sim::SonarDtype::kFloat32, 500.0) && met;
  return met ? 0 : 1;
}
