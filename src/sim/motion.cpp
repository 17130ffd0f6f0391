#include "hull_modelling/sim/motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace hull_modelling {
namespace sim {

namespace {

double wrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Minimum-jerk profile s(tau) and its first two derivatives for tau in [0, 1].
void minimumJerk(double tau, double* s, double* ds, double* dds) {
  const double t2 = tau * tau, t3 = t2 * tau;
  *s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  *ds = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
  *dds = 60.0 * tau - 180.0 * t2 + 120.0 * t3;
}

// The peak speed of a minimum-jerk segment is 1.875 times its mean speed.
constexpr double kPeakOverMean = 1.875;

}  // namespace

WaypointTrajectory::WaypointTrajectory(std::vector<Waypoint> waypoints, const Limits& limits,
                                       double start_time)
    : limits_(limits), start_(start_time) {
  if (waypoints.empty()) throw std::invalid_argument("a trajectory needs at least one waypoint");
  if (!(limits.max_speed > 0) || !(limits.max_yaw_rate > 0)) {
    throw std::invalid_argument("trajectory speed limits must be positive");
  }
  double t = start_time + waypoints.front().hold;
  for (size_t i = 1; i < waypoints.size(); ++i) {
    const Waypoint& a = waypoints[i - 1];
    const Waypoint& b = waypoints[i];
    const double distance = (b.position - a.position).norm();
    // The tilt unit turns no faster than the body.
    const double turn = std::max(std::abs(wrapAngle(b.yaw - a.yaw)), std::abs(b.tilt - a.tilt));
    const double duration =
        std::max({limits.min_segment, kPeakOverMean * distance / limits.max_speed,
                  kPeakOverMean * turn / limits.max_yaw_rate});
    segments_.push_back(Segment{t, t + duration, a, b});
    t += duration + b.hold;
  }
  if (segments_.empty()) {
    segments_.push_back(Segment{start_time, t, waypoints.front(), waypoints.front()});
  }
  end_ = t;
}

BodyState WaypointTrajectory::state(double t) const {
  t = std::clamp(t, start_, end_);
  // The segment that contains t, or the hold after the last one before t.
  auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                             [](double v, const Segment& s) { return v < s.t0; });
  const Segment& seg = it == segments_.begin() ? segments_.front() : *(it - 1);
  const double duration = seg.t1 - seg.t0;
  const double tau = duration > 0 ? std::clamp((t - seg.t0) / duration, 0.0, 1.0) : 1.0;
  double s, ds, dds;
  minimumJerk(tau, &s, &ds, &dds);
  if (t < seg.t0) s = ds = dds = 0.0;  // holding before the first segment
  if (tau >= 1.0) ds = dds = 0.0;
  const Eigen::Vector3d delta = seg.to.position - seg.from.position;
  const double turn = wrapAngle(seg.to.yaw - seg.from.yaw);
  BodyState out;
  const Eigen::Vector3d p = seg.from.position + s * delta;
  const double yaw = seg.from.yaw + s * turn;
  out.tilt = seg.from.tilt + s * (seg.to.tilt - seg.from.tilt);
  if (duration > 0) {
    out.velocity = delta * ds / duration;
    out.acceleration = delta * dds / (duration * duration);
    out.yaw_rate = turn * ds / duration;
  }
  Eigen::Matrix3d r = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  if (limits_.tilt_with_acceleration) {
    // A multirotor tilts its thrust towards the acceleration.
    const Eigen::Vector3d a_body = r.transpose() * out.acceleration;
    const double pitch = std::atan2(a_body.x(), 9.81);
    const double roll = -std::atan2(a_body.y(), 9.81);
    r = r * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
        Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  }
  out.pose.linear() = r;
  out.pose.translation() = p;
  return out;
}

Waypoint markerLook(const World& world, const MissionConfig& m, const Eigen::Vector3d& from) {
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  const Eigen::Vector3d c = earth_T_tag.translation();
  Eigen::Vector3d out = -earth_T_tag.linear().col(2);  // the tag's z points into the surface
  out.z() = 0.0;
  if (out.norm() < 1e-6) throw std::invalid_argument("the marker faces up or down");
  out.normalize();
  Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(out);
  if (side.dot(from - c) < 0) side = -side;
  const double a = m.marker_look_angle;
  const Eigen::Vector3d view = std::cos(a) * out + std::sin(a) * side;
  Waypoint look;
  look.position = c + m.marker_look_distance * view + Eigen::Vector3d(0, 0, m.marker_look_rise);
  look.yaw = std::atan2(-view.y(), -view.x());
  look.hold = m.marker_look_hold;
  return look;
}

WaypointTrajectory mavMission(const World& world, const HullWorldConfig& hull,
                              const TankWorldConfig& tank, const MissionConfig& m,
                              double start_time) {
  WaypointTrajectory::Limits limits;
  limits.max_speed = m.max_speed;
  limits.max_yaw_rate = 0.5;
  limits.tilt_with_acceleration = true;
  std::vector<Waypoint> w;
  auto add = [&w](const Eigen::Vector3d& p, double yaw, double hold = 0.0) {
    w.push_back(Waypoint{p, yaw, hold});
  };
  if (world.name == "tank") {
    // Circles around the tank, facing its wall, starting from the ground.
    const double r = tank.radius + m.standoff;
    add({r, 0.0, 0.15}, M_PI, 2.0);
    add({r, 0.0, 3.0}, M_PI, 1.0);
    // The first circle turns towards the marker and looks at it on the way.
    const bool look = m.marker_look_distance > 0;
    const Eigen::Vector3d c = (world.earth_T_hull * world.marker.hull_T_tag).translation();
    const double to = std::atan2(c.y(), c.x());
    const double first = look && to < 0 ? -1.0 : 1.0;
    const double look_at = std::abs(to);  // the marker's angle along the first circle
    bool looked = !look;
    for (size_t k = 0; k < m.heights.size(); ++k) {
      const double z = m.heights[k];
      const int steps = 36;
      for (int i = 0; i <= steps; ++i) {
        const double along = 2.0 * M_PI * i / steps;
        if (!looked && along >= look_at) {
          w.push_back(markerLook(world, m, w.back().position));
          looked = true;
        }
        const double phi = (k % 2 ? -first : first) * along;
        add({r * std::cos(phi), r * std::sin(phi), z}, wrapAngle(phi + M_PI));
      }
    }
    add({r, 0.0, 3.0}, M_PI, 1.0);
    add({r, 0.0, 0.15}, M_PI, 2.0);
    return WaypointTrajectory(w, limits, start_time);
  }
  // Hull: take off from the quay ahead of the bow, fly around the bow to the
  // starboard side, raster passes facing the shell (yaw +90 deg looks at +y),
  // back around the bow, land where it took off.
  const double half = 0.5 * hull.length;
  const double y_quay = 0.5 * hull.beam * 1.05 + hull.quay_gap;
  const double ground = hull.quay_height;
  const Eigen::Vector3d pad(half + 8.0, y_quay + 6.0, ground + 0.15);
  const double y_side = -(0.5 * hull.beam * 1.05 + m.standoff);
  add(pad, -M_PI / 2, 2.0);
  add(pad + Eigen::Vector3d(0, 0, 3.0), -M_PI / 2, 1.0);
  const double z0 = m.heights.empty() ? 3.0 : m.heights.front();
  add({half + 12.0, 0.0, std::max(z0, ground + 3.0)}, -M_PI / 2);
  if (m.marker_look_distance > 0) {
    // The marker first: straight there when that stays 3 m clear of the shell,
    // else by the start of the first pass.
    const Waypoint look = markerLook(world, m, w.back().position);
    const Eigen::Vector3d a = w.back().position, b = look.position;
    double clearance = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 50; ++i) {
      const Eigen::Vector3d p = a + (b - a) * (i / 50.0);
      for (double x = -half; x <= half; x += 0.5) {
        const double y = hullHalfBreadth(hull, x, p.z());
        clearance = std::min(clearance, std::hypot(p.x() - x, std::abs(p.y()) - y));
      }
    }
    if (clearance < 3.0) {
      // Along the first pass to abeam of the look point, then in to it.
      add({half + 4.0, y_side, z0}, M_PI / 2);
      add({look.position.x(), y_side, z0}, M_PI / 2);
    }
    w.push_back(look);
  }
  for (size_t k = 0; k < m.heights.size(); ++k) {
    const double z = m.heights[k];
    const bool aft = k % 2 == 0;
    add({aft ? half + 4.0 : -half - 6.0, y_side, z}, M_PI / 2, 0.5);
    add({aft ? -half - 6.0 : half + 4.0, y_side, z}, M_PI / 2, 0.5);
  }
  const double z_last = m.heights.empty() ? 3.0 : m.heights.back();
  add({half + 4.0, y_side, z_last}, M_PI / 2);
  add({half + 12.0, 0.0, std::max(z_last, ground + 3.0)}, M_PI / 2);
  add(pad + Eigen::Vector3d(0, 0, 3.0), -M_PI / 2, 1.0);
  add(pad, -M_PI / 2, 2.0);
  return WaypointTrajectory(w, limits, start_time);
}

WaypointTrajectory auvMission(const World& world, const HullWorldConfig& hull,
                              const TankWorldConfig& tank, const MissionConfig& m,
                              double start_time, double tilt_pivot_ahead) {
  if (!world.has_water) {
    throw std::invalid_argument("the " + world.name + " world has no water for the AUV");
  }
  for (double depth : m.depths) {
    if (!(depth > 0)) throw std::invalid_argument("the AUV's depths must be below the water");
  }
  WaypointTrajectory::Limits limits;
  limits.max_speed = m.auv_max_speed;
  limits.max_yaw_rate = 0.2;
  std::vector<Waypoint> w;
  if (world.name == "tank") {
    // Circles inside the tank, the body facing the wall (yaw along the radius):
    // chords of about 2 m, which cut 4 cm into the standoff at most, on a
    // circle `auv_standoff` inside the wall's flats.
    const double wall = tank.radius * std::cos(M_PI / tank.segments);
    const double r = wall - m.auv_standoff;
    if (!(r > 0)) throw std::invalid_argument("the AUV's standoff exceeds the tank's radius");
    const Eigen::Vector2d c = world.water_centre;
    const int steps = std::max(8, static_cast<int>(std::ceil(2.0 * M_PI * r / 2.0)));
    for (size_t k = 0; k < m.depths.size(); ++k) {
      const double z = world.water_level - m.depths[k];
      if (z < 0.5) throw std::invalid_argument("the AUV's depths reach the tank's floor");
      const double turn = k % 2 == 0 ? 1.0 : -1.0;
      // Each circle starts where the last ended: the depth changes straight down the wall.
      for (int i = 0; i <= steps; ++i) {
        const double phi = turn * 2.0 * M_PI * i / steps;
        w.push_back(Waypoint{{c.x() + r * std::cos(phi), c.y() + r * std::sin(phi), z},
                             wrapAngle(phi),
                             i == 0 ? 1.0 : 0.0});
      }
    }
    return WaypointTrajectory(w, limits, start_time);
  }
  // Follow the shell at a constant distance along its normal: waypoints every
  // 4 m along the middle 70 % of the length, where the sides are nearly
  // parallel. Below the water the section curves in towards the keel, so the
  // shell leans out over the AUV: the normal at depth z points down by the
  // slope of the half-breadth there, and the tilt unit pitches up as much to
  // look along the normal through the AUV.
  const double span = 0.35 * hull.length;
  const int stations = std::max(2, static_cast<int>(2 * span / 4.0));
  auto slope = [&](double x, double z) {
    const double h = 0.05, top = std::min(z + h, 0.0);
    return std::atan((hullHalfBreadth(hull, x, top) - hullHalfBreadth(hull, x, z - h)) /
                     (top - (z - h)));
  };
  auto sidePoint = [&](double x, double z, double yaw, double hold) {
    // The foot of the normal through the AUV lies up the shell by standoff
    // sin(slope) (a fixed point: the slope changes slowly with depth).
    double foot = z;
    for (int i = 0; i < 20; ++i)
      foot = std::min(0.0, z + m.auv_standoff * std::sin(slope(x, foot)));
    const double y = -(hullHalfBreadth(hull, x, foot) + m.auv_standoff * std::cos(slope(x, foot)));
    // The tilt unit, `tilt_pivot_ahead` closer to the shell (the body faces +y),
    // looks at the closest point of the section (5 mm steps within 2 m of depth).
    const double yp = y + tilt_pivot_ahead;
    double best = std::numeric_limits<double>::infinity(), tilt = 0.0;
    for (double zs = std::min(0.0, z + 2.0); zs >= z - 2.0; zs -= 0.005) {
      const double dy = -hullHalfBreadth(hull, x, zs) - yp, dz = zs - z;
      if (dy * dy + dz * dz < best) {
        best = dy * dy + dz * dz;
        tilt = -std::atan2(dz, dy);  // positive down
      }
    }
    return Waypoint{Eigen::Vector3d(x, y, z), yaw, hold, m.auv_tilt_to_shell ? tilt : 0.0};
  };
  for (size_t k = 0; k < m.depths.size(); ++k) {
    const double z = world.water_level - m.depths[k];
    const double x_start = (k % 2 == 0) ? span : -span;
    if (k > 0) {
      // Change depth in small steps so the path keeps its distance to the
      // curved section of the shell.
      const double z_prev = world.water_level - m.depths[k - 1];
      const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(z - z_prev) / 0.25)));
      for (int i = 1; i < steps; ++i) {
        w.push_back(sidePoint(x_start, z_prev + (z - z_prev) * i / steps, M_PI / 2, 0.0));
      }
    }
    for (int i = 0; i <= stations; ++i) {
      const double f = static_cast<double>(i) / stations;
      w.push_back(sidePoint(x_start * (1.0 - 2.0 * f), z, M_PI / 2, i == 0 ? 1.0 : 0.0));
    }
  }
  return WaypointTrajectory(w, limits, start_time);
}

DriftModel::DriftModel(const DriftConfig& config, double start_time, double end_time, uint32_t seed)
    : config_(config), start_(start_time) {
  const size_t n = static_cast<size_t>(std::ceil(std::max(0.0, end_time - start_time) / step_)) + 2;
  std::mt19937 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  walk_.resize(n, Eigen::Vector4d::Zero());
  const double sq = std::sqrt(step_);
  for (size_t k = 1; k < n; ++k) {
    Eigen::Vector4d d(config.translation_walk * gauss(rng), config.translation_walk * gauss(rng),
                      config.vertical_walk * gauss(rng), config.yaw_walk * gauss(rng));
    walk_[k] = walk_[k - 1] + sq * d;
    walk_[k].head<3>() += config.bias * step_;
  }
}

Eigen::Isometry3d DriftModel::at(double t) const {
  const double f = std::clamp((t - start_) / step_, 0.0, static_cast<double>(walk_.size() - 1));
  const size_t k = std::min(static_cast<size_t>(f), walk_.size() - 2);
  const double s = f - k;
  const Eigen::Vector4d v = (1 - s) * walk_[k] + s * walk_[k + 1];
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitZ()).toRotationMatrix();
  d.translation() = v.head<3>();
  return d;
}

}  // namespace sim
}  // namespace hull_modelling
