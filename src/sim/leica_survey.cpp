#include "hull_modelling/sim/leica_survey.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "hull_modelling/sim/camera.h"

namespace hull_modelling {
namespace sim {

std::vector<Eigen::Vector3d> defaultLeicaStations(const World& world) {
  if (world.name == "tank") {
    // Outside the bund, a third of the way round from each other.
    std::vector<Eigen::Vector3d> s;
    const double r = world.structure_box.sizes().x() * 0.5 + 26.0;
    for (double a : {0.2, 0.2 + 2.0 * M_PI / 3.0, 0.2 + 4.0 * M_PI / 3.0}) {
      s.emplace_back(r * std::cos(a), r * std::sin(a), 0.0);
    }
    return s;
  }
  // The far quay across the basin, looking at the starboard side.
  const Eigen::AlignedBox3d box = world.structure_box.transformed(world.earth_T_hull);
  const double y = box.min().y() - world.far_quay_distance + 3.0;
  const double length = box.sizes().x();
  return {Eigen::Vector3d(box.center().x() - 0.25 * length, y, world.far_quay_height),
          Eigen::Vector3d(box.center().x() + 0.25 * length, y, world.far_quay_height)};
}

leica::Export simulateLeicaSurvey(const RayCaster& caster, const LeicaSurveyConfig& c,
                                  uint32_t seed) {
  const World& world = caster.world();
  const Eigen::Isometry3d& earth_T_hull = world.earth_T_hull;
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  leica::Export out;
  const std::vector<Eigen::Vector3d> stations =
      c.stations.empty() ? defaultLeicaStations(world) : c.stations;

  // Corners of the structure's box in `earth`, to bound each scan.
  const Eigen::AlignedBox3d& b = world.structure_box;
  std::vector<Eigen::Vector3d> corners;
  for (int i = 0; i < 8; ++i) {
    corners.push_back(earth_T_hull * Eigen::Vector3d((i & 1) ? b.max().x() : b.min().x(),
                                                     (i & 2) ? b.max().y() : b.min().y(),
                                                     (i & 4) ? b.max().z() : b.min().z()));
  }
  for (size_t k = 0; k < stations.size(); ++k) {
    leica::InstrumentSetup setup;
    setup.id = "setup_" + std::to_string(k + 1);
    setup.station_name = "station_" + std::to_string(k + 1);
    setup.station = stations[k] + c.grid_origin;
    setup.instrument_height = c.instrument_height;
    out.points.push_back(
        leica::SurveyedPoint{setup.station_name, setup.station, c.start_time, "reference"});
    const Eigen::Vector3d origin = stations[k] + Eigen::Vector3d(0, 0, c.instrument_height);
    // Angular box of the structure seen from here (azimuth about up, from east).
    const Eigen::Vector3d centre = earth_T_hull * b.center() - origin;
    const double az0 = std::atan2(centre.y(), centre.x());
    double az_min = 0, az_max = 0, el_min = 1e9, el_max = -1e9;
    for (const Eigen::Vector3d& p : corners) {
      const Eigen::Vector3d d = p - origin;
      const double az = std::remainder(std::atan2(d.y(), d.x()) - az0, 2.0 * M_PI);
      az_min = std::min(az_min, az);
      az_max = std::max(az_max, az);
      const double el = std::atan2(d.z(), std::hypot(d.x(), d.y()));
      el_min = std::min(el_min, el);
      el_max = std::max(el_max, el);
    }
    const int cols = std::min(4000, static_cast<int>((az_max - az_min) / c.angular_step) + 1);
    const int rows = std::min(4000, static_cast<int>((el_max - el_min) / c.angular_step) + 1);
    leica::Scan scan;
    scan.name = "scan_" + std::to_string(k + 1);
    scan.start_time = c.start_time + 600.0 * k;
    const bool colour = c.colour && k == 0;
    scan.layout =
        colour ? leica::SdbLayout::kHeader520Record23Rgb : leica::SdbLayout::kHeader520Record20;
    for (int v = 0; v < rows; ++v) {
      const double el = el_max - v * c.angular_step;  // top row first
      for (int h = 0; h < cols; ++h) {
        const double az = az0 + az_min + h * c.angular_step;
        const Eigen::Vector3d dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                  std::sin(el));
        const double noise = gauss(rng);
        const RayHit hit = caster.cast(origin, dir, 1.0, c.max_range, WaterMode::kStop);
        if (!hit.hit || hit.material == Material::kWater) continue;
        const double cos_inc = std::max(0.0, -hit.normal.dot(dir));
        const double range = hit.distance + c.range_noise * noise;
        const double strength =
            materialReflectivity(hit.material) * cos_inc / (1.0 + range / 100.0);
        const uint16_t intensity =
            static_cast<uint16_t>(std::clamp(60000.0 * strength, 1.0, 65535.0));
        const uint16_t snr = static_cast<uint16_t>(std::clamp(400.0 * strength, 1.0, 65535.0));
        std::optional<common::Rgb> rgb;
        if (colour) {
          const Eigen::Vector3d normal =
              hit.on_structure ? Eigen::Vector3d(earth_T_hull.linear().transpose() * hit.normal)
                               : hit.normal;
          const Eigen::Vector3f a = surfaceAlbedo(hit.material, hit.local_point, normal) * 255.0f;
          rgb = common::Rgb{static_cast<uint8_t>(std::clamp(a.x(), 0.f, 255.f)),
                            static_cast<uint8_t>(std::clamp(a.y(), 0.f, 255.f)),
                            static_cast<uint8_t>(std::clamp(a.z(), 0.f, 255.f))};
        }
        scan.points.push_back((range * dir).cast<float>(), intensity, snr, static_cast<uint16_t>(h),
                              static_cast<uint16_t>(v), rgb);
      }
    }
    scan.declared_points = scan.points.size();
    scan.colour = colour;
    setup.scans.push_back(std::move(scan));
    out.setups.push_back(std::move(setup));
  }
  // The marker's corners, surveyed with a prism-less shot each.
  const double s = 0.5 * world.marker.size;
  const Eigen::Vector2d tag_corners[4] = {{-s, s}, {s, s}, {s, -s}, {-s, -s}};
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d p = earth_T_hull * world.marker.hull_T_tag *
                              Eigen::Vector3d(tag_corners[i].x(), tag_corners[i].y(), 0.0);
    const Eigen::Vector3d noisy =
        p + c.point_noise * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    out.points.push_back(leica::SurveyedPoint{"marker_c" + std::to_string(i), noisy + c.grid_origin,
                                              c.start_time + 60.0 * (i + 1), "measured"});
  }
  return out;
}

}  // namespace sim
}  // namespace hull_modelling
