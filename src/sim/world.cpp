#include "hull_modelling/sim/world.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>

namespace hull_modelling {
namespace sim {

namespace {
// Side flare above the waterline: the half-breadth grows by 5 % up to the deck.
constexpr double kHullFlare = 0.05;
}  // namespace

const char* materialName(Material m) {
  switch (m) {
    case Material::kHull:
      return "hull";
    case Material::kDeck:
      return "deck";
    case Material::kSuperstructure:
      return "superstructure";
    case Material::kFunnel:
      return "funnel";
    case Material::kAppendage:
      return "appendage";
    case Material::kQuay:
      return "quay";
    case Material::kGround:
      return "ground";
    case Material::kStair:
      return "stair";
    case Material::kPipe:
      return "pipe";
    case Material::kMarker:
      return "marker";
    case Material::kWater:
      return "water";
    case Material::kUnderwaterHull:
      return "underwater hull";
  }
  return "unknown";
}

float materialReflectivity(Material m) {
  switch (m) {
    case Material::kHull:
      return 0.35f;
    case Material::kDeck:
      return 0.3f;
    case Material::kSuperstructure:
      return 0.7f;
    case Material::kFunnel:
      return 0.5f;
    case Material::kAppendage:
      return 0.25f;
    case Material::kQuay:
      return 0.4f;
    case Material::kGround:
      return 0.2f;
    case Material::kStair:
      return 0.45f;
    case Material::kPipe:
      return 0.55f;
    case Material::kMarker:
      return 0.8f;
    case Material::kWater:
      return 0.02f;
    case Material::kUnderwaterHull:
      return 0.25f;
  }
  return 0.3f;
}

double WorldPart::area() const {
  double a = 0.0;
  const auto& v = mesh.vertices.points;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    a += 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).cast<double>().norm();
  }
  return a;
}

namespace {

// Adds vertices and triangles to a WorldPart; skips degenerate triangles.
class MeshBuilder {
 public:
  explicit MeshBuilder(WorldPart* part) : part_(part) {}

  int vertex(const Eigen::Vector3d& p) {
    part_->mesh.vertices.push_back(p.cast<float>());
    return static_cast<int>(part_->mesh.vertices.size()) - 1;
  }

  void triangle(int a, int b, int c, Material m) {
    if (a == b || b == c || a == c) return;
    part_->mesh.triangles.emplace_back(a, b, c);
    part_->materials.push_back(m);
  }

  // Corners counter-clockwise as seen from the side the normal points to.
  void quad(int a, int b, int c, int d, Material m) {
    triangle(a, b, c, m);
    triangle(a, c, d, m);
  }

  void box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, Material m,
           const Eigen::Isometry3d& pose = Eigen::Isometry3d::Identity()) {
    int v[8];
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d p((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                              (i & 4) ? hi.z() : lo.z());
      v[i] = vertex(pose * p);
    }
    quad(v[0], v[2], v[3], v[1], m);  // bottom (-z)
    quad(v[4], v[5], v[7], v[6], m);  // top (+z)
    quad(v[0], v[1], v[5], v[4], m);  // -y
    quad(v[2], v[6], v[7], v[3], m);  // +y
    quad(v[0], v[4], v[6], v[2], m);  // -x
    quad(v[1], v[3], v[7], v[5], m);  // +x
  }

  // A cylinder from `base` along unit `axis`, with end caps.
  void cylinder(const Eigen::Vector3d& base, const Eigen::Vector3d& axis, double radius,
                double length, int segments, Material m, bool caps = true) {
    const Eigen::Vector3d a = axis.normalized();
    const Eigen::Vector3d u = a.unitOrthogonal();
    const Eigen::Vector3d w = a.cross(u);
    std::vector<int> bottom(segments), top(segments);
    for (int i = 0; i < segments; ++i) {
      const double phi = 2.0 * M_PI * i / segments;
      const Eigen::Vector3d r = radius * (std::cos(phi) * u + std::sin(phi) * w);
      bottom[i] = vertex(base + r);
      top[i] = vertex(base + r + length * a);
    }
    for (int i = 0; i < segments; ++i) {
      const int j = (i + 1) % segments;
      quad(bottom[i], bottom[j], top[j], top[i], m);
    }
    if (!caps) return;
    const int cb = vertex(base), ct = vertex(base + length * a);
    for (int i = 0; i < segments; ++i) {
      const int j = (i + 1) % segments;
      triangle(cb, bottom[j], bottom[i], m);
      triangle(ct, top[i], top[j], m);
    }
  }

  // A parametric surface f(u, v) over [0,1]^2 sampled nu x nv cells.
  void surface(const std::function<Eigen::Vector3d(double, double)>& f, int nu, int nv, Material m,
               bool flip = false) {
    // A surface that closes on itself (a cylinder's u = 1 is its u = 0) shares
    // the seam's vertices: two rows of vertices a rounding error apart leave a
    // crack that rays slip through.
    auto closes = [&](double u0, double v0, double u1, double v1) {
      return (f(u0, v0) - f(u1, v1)).norm() < 1e-6;
    };
    const bool closed_u = nu > 1 && closes(0.0, 0.0, 1.0, 0.0) && closes(0.0, 1.0, 1.0, 1.0);
    const bool closed_v = nv > 1 && closes(0.0, 0.0, 0.0, 1.0) && closes(1.0, 0.0, 1.0, 1.0);
    std::vector<int> idx((nu + 1) * (nv + 1));
    for (int j = 0; j <= nv; ++j) {
      for (int i = 0; i <= nu; ++i) {
        if (closed_u && i == nu) {
          idx[j * (nu + 1) + i] = idx[j * (nu + 1)];
        } else if (closed_v && j == nv) {
          idx[j * (nu + 1) + i] = idx[i];
        } else {
          idx[j * (nu + 1) + i] = vertex(f(double(i) / nu, double(j) / nv));
        }
      }
    }
    for (int j = 0; j < nv; ++j) {
      for (int i = 0; i < nu; ++i) {
        const int a = idx[j * (nu + 1) + i], b = idx[j * (nu + 1) + i + 1];
        const int c = idx[(j + 1) * (nu + 1) + i + 1], d = idx[(j + 1) * (nu + 1) + i];
        if (flip) {
          quad(a, d, c, b, m);
        } else {
          quad(a, b, c, d, m);
        }
      }
    }
  }

 private:
  WorldPart* part_;
};

void transform(WorldPart* part, const Eigen::Isometry3d& t) {
  const Eigen::Isometry3f tf = t.cast<float>();
  for (Eigen::Vector3f& p : part->mesh.vertices.points) p = tf * p;
  for (Eigen::Vector3f& n : part->mesh.vertices.normals) n = tf.linear() * n;
}

// The `hull` frame a tag defines (frames::referenceTagPose): origin at the tag
// centre, x along its rows, y into the surface, z up. Returns part_T_hull.
Eigen::Isometry3d hullFrameOf(const Eigen::Isometry3d& part_T_tag) {
  Eigen::Matrix3d hull_R_tag;
  hull_R_tag << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  Eigen::Isometry3d part_T_hull = part_T_tag;
  part_T_hull.linear() = part_T_tag.linear() * hull_R_tag.transpose();
  return part_T_hull;
}

Eigen::AlignedBox3d boxOf(const WorldPart& part) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3f& p : part.mesh.vertices.points) box.extend(p.cast<double>());
  return box;
}

// A marker plate (white border included: 10 cells for the 8-cell black square of
// tag36h11) centred at `centre`, facing along `outward`, with `right` along the
// plate's x axis. Returns the tag pose in the part's frame.
Eigen::Isometry3d addMarkerPlate(MeshBuilder* b, const Eigen::Vector3d& centre,
                                 const Eigen::Vector3d& outward, const Eigen::Vector3d& right,
                                 double tag_size) {
  const Eigen::Vector3d z = -outward.normalized();
  const Eigen::Vector3d x = (right - right.dot(z) * z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << x, y, z;
  pose.translation() = centre;
  const double h = 0.5 * tag_size * 10.0 / 8.0;
  // Corners counter-clockwise seen from the front (outward side): the front looks
  // along +z, so with x right and y down the order is (-h,-h),(−h,h),(h,h),(h,-h).
  const int v0 = b->vertex(pose * Eigen::Vector3d(-h, -h, 0));
  const int v1 = b->vertex(pose * Eigen::Vector3d(-h, h, 0));
  const int v2 = b->vertex(pose * Eigen::Vector3d(h, h, 0));
  const int v3 = b->vertex(pose * Eigen::Vector3d(h, -h, 0));
  b->quad(v0, v1, v2, v3, Material::kMarker);
  return pose;
}

}  // namespace

double hullHalfBreadth(const HullWorldConfig& c, double x, double z) {
  const double fx = std::max(0.0, 1.0 - std::pow(std::abs(2.0 * x / c.length), c.fullness));
  const double gz = z < 0 ? std::max(0.0, 1.0 - std::pow(std::abs(z / c.draught), 3.0))
                          : 1.0 + kHullFlare * std::min(z, c.freeboard) / c.freeboard;
  return 0.5 * c.beam * fx * gz;
}

World makeHullWorld(const HullWorldConfig& c) {
  World world;
  world.name = "hull";
  world.has_water = true;
  world.water_level = 0.0;
  const double L = c.length, B = c.beam, T = c.draught, F = c.freeboard;
  const double flare = kHullFlare;
  auto halfBreadth = [&](double x, double z) { return hullHalfBreadth(c, x, z); };

  // Everything of the ship is first built in ship coordinates, then shifted so
  // that the marker centre is the origin of `hull`.
  WorldPart& ship = world.structure;
  MeshBuilder b(&ship);
  const int ns = c.stations, nl = c.levels;
  // Vertices of both sides; where the half-breadth is zero (keel line, stem and
  // stern) both sides share one vertex so the shell is closed.
  std::vector<int> port((ns + 1) * (nl + 1)), stbd((ns + 1) * (nl + 1));
  auto stationX = [&](int i) { return -0.5 * L + L * i / ns; };
  auto levelZ = [&](int j) { return -T + (T + F) * j / nl; };
  for (int j = 0; j <= nl; ++j) {
    for (int i = 0; i <= ns; ++i) {
      const double x = stationX(i), z = levelZ(j);
      const double y = halfBreadth(x, z);
      const int k = j * (ns + 1) + i;
      port[k] = b.vertex({x, y, z});
      stbd[k] = y > 1e-9 ? b.vertex({x, -y, z}) : port[k];
    }
  }
  for (int j = 0; j < nl; ++j) {
    for (int i = 0; i < ns; ++i) {
      const int a = j * (ns + 1) + i, bb = a + 1, cc = a + ns + 2, d = a + ns + 1;
      // Outward normals: +y on the port side, -y on the starboard side. Below
      // the waterline the shell is fouled (the quad across it is not).
      const Material m = levelZ(j + 1) <= 1e-9 ? Material::kUnderwaterHull : Material::kHull;
      b.quad(port[a], port[d], port[cc], port[bb], m);
      b.quad(stbd[a], stbd[bb], stbd[cc], stbd[d], m);
    }
  }
  for (int i = 0; i < ns; ++i) {
    const int a = nl * (ns + 1) + i;
    b.quad(stbd[a], stbd[a + 1], port[a + 1], port[a], Material::kDeck);
  }
  // Deck house and funnel aft.
  const double house_x0 = -0.5 * L + 0.1 * L, house_x1 = house_x0 + 0.15 * L;
  const double house_half = 0.8 * halfBreadth(house_x0, F);
  b.box({house_x0, -house_half, F - 0.01}, {house_x1, house_half, F + 8.0},
        Material::kSuperstructure);
  b.cylinder({0.5 * (house_x0 + house_x1), 0.0, F + 8.0 - 0.01}, Eigen::Vector3d::UnitZ(), 1.3, 5.0,
             24, Material::kFunnel);
  // Bilge keels: fins along the turn of the bilge over the middle half.
  const double zb = -0.8 * T;
  for (int side : {1, -1}) {
    b.surface(
        [&](double u, double v) -> Eigen::Vector3d {
          const double x = -0.25 * L + 0.5 * L * u;
          const double y = halfBreadth(x, zb);
          const Eigen::Vector3d out = Eigen::Vector3d(0, side, -1).normalized();
          return Eigen::Vector3d(x, side * y, zb) + 0.45 * v * out;
        },
        40, 1, Material::kAppendage, side < 0);
  }
  // Sacrificial anodes on both sides below the water.
  for (double x : {-0.3 * L, -0.1 * L, 0.1 * L, 0.3 * L}) {
    for (int side : {1, -1}) {
      const double z = -0.4 * T;
      const double y = side * (halfBreadth(x, z) - 0.05);
      const double out = side * 0.18;
      b.box({x - 0.3, std::min(y, y + out), z - 0.1}, {x + 0.3, std::max(y, y + out), z + 0.1},
            Material::kAppendage);
    }
  }
  // Propeller (hub and four blades) and rudder behind the stern.
  const double xp = -0.5 * L - 1.2, zp = -0.55 * T;
  b.cylinder({xp + 0.6, 0, zp}, -Eigen::Vector3d::UnitX(), 0.45, 1.2, 16, Material::kAppendage);
  for (int k = 0; k < 4; ++k) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(xp, 0, zp);
    pose.rotate(Eigen::AngleAxisd(M_PI / 4 + k * M_PI / 2, Eigen::Vector3d::UnitX()));
    b.box({-0.08, -0.35, 0.3}, {0.08, 0.35, std::min(1.9, 0.9 * T + zp)}, Material::kAppendage,
          pose);
  }
  b.box({xp - 3.0, -0.15, -0.95 * T}, {xp - 1.2, 0.15, -0.1 * T}, Material::kAppendage);

  // Deck fittings: railings along both deck edges, hatch coamings, a foremast.
  for (int side : {1, -1}) {
    const double x_start = -0.5 * L + 3.0, x_end = 0.5 * L - 3.0;
    const int posts = static_cast<int>((x_end - x_start) / 2.0);
    for (int k = 0; k <= posts; ++k) {
      const double x = x_start + (x_end - x_start) * k / posts;
      const double y = side * (halfBreadth(x, F) - 0.15);
      b.box({x - 0.03, y - 0.03, F - 0.01}, {x + 0.03, y + 0.03, F + 1.0}, Material::kDeck);
      if (k == posts) continue;
      const double xn = x_start + (x_end - x_start) * (k + 1) / posts;
      const double yn = side * (halfBreadth(xn, F) - 0.15);
      Eigen::Isometry3d rail = Eigen::Isometry3d::Identity();
      rail.translation() = Eigen::Vector3d(x, y, F + 1.0);
      rail.rotate(Eigen::AngleAxisd(std::atan2(yn - y, xn - x), Eigen::Vector3d::UnitZ()));
      b.box({0.0, -0.025, -0.05}, {std::hypot(xn - x, yn - y), 0.025, 0.0}, Material::kDeck, rail);
    }
  }
  for (double xc : {-0.05 * L, 0.12 * L, 0.29 * L}) {
    const double half = 0.3 * halfBreadth(xc + 4.0, F);
    b.box({xc - 4.0, -half, F - 0.01}, {xc + 4.0, half, F + 1.2}, Material::kDeck);
  }
  b.cylinder({0.42 * L, 0.0, F - 0.01}, Eigen::Vector3d::UnitZ(), 0.3, 10.0, 16,
             Material::kSuperstructure);

  // The marker on the starboard side, upright on a bracket with its rows along
  // the ship (so that `hull` has the ship's axes), 2 cm clear of the flared and
  // curved shell behind any part of the plate.
  const double xm = c.marker_x, zm = c.marker_height;
  const double plate = 0.5 * c.marker_size * 10.0 / 8.0;
  double clearance = 0.0;
  for (double dx : {-plate, 0.0, plate}) {
    for (double dz : {-plate, 0.0, plate}) {
      clearance = std::max(clearance, halfBreadth(xm + dx, zm + dz) - halfBreadth(xm, zm));
    }
  }
  const Eigen::Vector3d outward(0.0, -1.0, 0.0);
  const Eigen::Vector3d centre(xm, -halfBreadth(xm, zm) - clearance - 0.02, zm);
  const Eigen::Isometry3d ship_T_tag =
      addMarkerPlate(&b, centre, outward, Eigen::Vector3d::UnitX(), c.marker_size);
  world.marker.id = c.marker_id;
  world.marker.size = c.marker_size;
  world.earth_T_hull = hullFrameOf(ship_T_tag);  // the ship's axes: its rows run along it
  world.marker.hull_T_tag = world.earth_T_hull.inverse() * ship_T_tag;
  transform(&ship, world.earth_T_hull.inverse());
  world.structure_box = boxOf(ship);

  // Surroundings in `earth` (= ship coordinates at rest): quay on the port side,
  // seabed below.
  MeshBuilder s(&world.surroundings);
  const double y_face = 0.5 * B * (1.0 + flare) + c.quay_gap;
  const double x0 = -0.5 * L - 40.0, x1 = 0.5 * L + 40.0;
  const size_t quay_first = world.surroundings.materials.size();
  s.box({x0, y_face, -c.water_depth}, {x1, y_face + 40.0, c.quay_height}, Material::kQuay);
  // The quay top (box triangles 2 and 3) is the ground the MAV takes off from.
  world.surroundings.materials[quay_first + 2] = Material::kGround;
  world.surroundings.materials[quay_first + 3] = Material::kGround;
  s.surface(
      [&](double u, double v) -> Eigen::Vector3d {
        return Eigen::Vector3d(x0 + (x1 - x0) * u, -80.0 + (y_face + 80.0) * v,
                               -c.water_depth - 0.01);
      },
      4, 4, Material::kGround);
  // The quay across the basin, off the starboard side, with a shed and bollards.
  if (c.far_quay_distance > 0) {
    const double y_far = -0.5 * B * (1.0 + flare) - c.far_quay_distance;
    s.box({x0, y_far - 40.0, -c.water_depth}, {x1, y_far, c.quay_height}, Material::kQuay);
    for (double x = x0 + 5.0; x < x1 - 4.0; x += 10.0) {
      s.cylinder({x, y_far - 1.0, c.quay_height - 0.01}, Eigen::Vector3d::UnitZ(), 0.25, 0.7, 12,
                 Material::kQuay);
    }
    s.box({-0.2 * L, y_far - 30.0, c.quay_height - 0.01},
          {0.35 * L, y_far - 15.0, c.quay_height + 9.0}, Material::kQuay);
    world.far_quay_distance = c.far_quay_distance;
    world.far_quay_height = c.quay_height;
  }
  // Quay furniture: bollards at the edge, light poles, a warehouse and two cranes.
  const double top = c.quay_height;
  for (double x = x0 + 5.0; x < x1 - 4.0; x += 10.0) {
    s.cylinder({x, y_face + 1.0, top - 0.01}, Eigen::Vector3d::UnitZ(), 0.25, 0.7, 12,
               Material::kQuay);
  }
  for (double x = x0 + 12.0; x < x1 - 4.0; x += 25.0) {
    s.cylinder({x, y_face + 8.0, top - 0.01}, Eigen::Vector3d::UnitZ(), 0.12, 10.0, 8,
               Material::kQuay);
  }
  s.box({-0.4 * L, y_face + 18.0, top - 0.01}, {0.3 * L, y_face + 36.0, top + 12.0},
        Material::kQuay);
  for (double xc : {-0.25 * L, 0.2 * L}) {
    for (double dx : {-4.0, 4.0}) {
      for (double dy : {3.0, 13.0}) {
        s.box({xc + dx - 0.5, y_face + dy - 0.5, top - 0.01},
              {xc + dx + 0.5, y_face + dy + 0.5, top + 25.0}, Material::kQuay);
      }
    }
    s.box({xc - 5.0, y_face - 25.0, top + 25.0}, {xc + 5.0, y_face + 16.0, top + 27.0},
          Material::kQuay);
  }
  return world;
}

World makeTankWorld(const TankWorldConfig& c) {
  World world;
  world.name = "tank";
  if (!(c.fill_level >= 0.0) || c.fill_level > c.height) {
    throw std::invalid_argument("the tank's fill level must be between 0 and its height");
  }
  // Flooded: the water ends at the wall's flats (the inner circle of its polygon),
  // so that it never pokes out between two of its vertices.
  world.has_water = c.fill_level > 0.0;
  if (world.has_water) {
    world.water_level = c.fill_level;
    world.water_radius = c.radius * std::cos(M_PI / c.segments);
    world.water_centre = Eigen::Vector2d::Zero();
  }
  WorldPart& tank = world.structure;
  MeshBuilder b(&tank);
  const double R = c.radius, H = c.height;
  const int n = c.segments;
  // Wall (outward normals) and a shallow conical roof.
  b.surface(
      [&](double u, double v) -> Eigen::Vector3d {
        const double phi = 2.0 * M_PI * u;
        return Eigen::Vector3d(R * std::cos(phi), R * std::sin(phi), H * v);
      },
      n, 20, Material::kHull);
  const int apex = b.vertex({0, 0, H + 0.1 * R});
  std::vector<int> rim(n);
  for (int i = 0; i < n; ++i) {
    // The wall's top row, to the last bit, so the roof meets it without a gap.
    const double phi = 2.0 * M_PI * (double(i) / n);
    rim[i] = b.vertex({R * std::cos(phi), R * std::sin(phi), H});
  }
  for (int i = 0; i < n; ++i) b.triangle(rim[i], rim[(i + 1) % n], apex, Material::kDeck);
  // A spiral stair around a quarter of the wall, 0.9 m wide, 0.2 m steps.
  const int steps = static_cast<int>(H / 0.25);
  for (int k = 0; k < steps; ++k) {
    const double phi = 0.25 * M_PI + 0.5 * M_PI * k / steps;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(R * std::cos(phi), R * std::sin(phi), 0.25 * (k + 1));
    pose.rotate(Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()));
    b.box({0.02, -0.5, -0.05}, {0.92, 0.5, 0.0}, Material::kStair, pose);
  }
  // Pipes leaving the tank near its base.
  for (double phi : {M_PI, 1.2 * M_PI, 0.6 * M_PI}) {
    const Eigen::Vector3d dir(std::cos(phi), std::sin(phi), 0);
    b.cylinder(Eigen::Vector3d(0, 0, 0.8) + (R - 0.1) * dir, dir, 0.3, 12.0, 20, Material::kPipe);
  }
  // Handrail posts and rail around the roof edge.
  const int posts = static_cast<int>(2.0 * M_PI * R / 2.0);
  for (int k = 0; k < posts; ++k) {
    const double phi = 2.0 * M_PI * k / posts, phn = 2.0 * M_PI * (k + 1) / posts;
    const Eigen::Vector3d p((R - 0.2) * std::cos(phi), (R - 0.2) * std::sin(phi), H);
    const Eigen::Vector3d q((R - 0.2) * std::cos(phn), (R - 0.2) * std::sin(phn), H);
    b.box({p.x() - 0.03, p.y() - 0.03, H - 0.01}, {p.x() + 0.03, p.y() + 0.03, H + 1.1},
          Material::kStair);
    Eigen::Isometry3d rail = Eigen::Isometry3d::Identity();
    rail.translation() = p + Eigen::Vector3d(0, 0, 1.1);
    rail.rotate(
        Eigen::AngleAxisd(std::atan2(q.y() - p.y(), q.x() - p.x()), Eigen::Vector3d::UnitZ()));
    b.box({0.0, -0.025, -0.05}, {(q - p).norm(), 0.025, 0.0}, Material::kStair, rail);
  }

  // Marker on the wall.
  const double a = c.marker_azimuth;
  const Eigen::Vector3d outward(std::cos(a), std::sin(a), 0);
  const Eigen::Vector3d right = (-outward).cross(Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d centre = (R + 0.02) * outward + Eigen::Vector3d(0, 0, c.marker_height);
  world.marker.id = c.marker_id;
  world.marker.size = c.marker_size;
  const Eigen::Isometry3d earth_T_tag = addMarkerPlate(&b, centre, outward, right, c.marker_size);
  world.earth_T_hull = hullFrameOf(earth_T_tag);
  world.marker.hull_T_tag = world.earth_T_hull.inverse() * earth_T_tag;
  transform(&tank, world.earth_T_hull.inverse());
  world.structure_box = boxOf(tank);

  MeshBuilder s(&world.surroundings);
  s.surface(
      [&](double u, double v) -> Eigen::Vector3d {
        return Eigen::Vector3d(-80 + 160 * u, -80 + 160 * v, 0.0);
      },
      8, 8, Material::kGround);
  // Surroundings: a bund wall with an opening, a neighbouring tank and a pipe rack.
  const double bund = R + 18.0;
  for (int k = 0; k < 72; ++k) {
    if (k == 0 || k == 71) continue;  // the opening faces +x, where the MAV takes off
    const double phi = 2.0 * M_PI * k / 72, phn = 2.0 * M_PI * (k + 1) / 72;
    const Eigen::Vector3d p(bund * std::cos(phi), bund * std::sin(phi), 0.0);
    const Eigen::Vector3d q(bund * std::cos(phn), bund * std::sin(phn), 0.0);
    Eigen::Isometry3d wall = Eigen::Isometry3d::Identity();
    wall.translation() = p;
    wall.rotate(
        Eigen::AngleAxisd(std::atan2(q.y() - p.y(), q.x() - p.x()), Eigen::Vector3d::UnitZ()));
    s.box({0.0, -0.15, -0.01}, {(q - p).norm(), 0.15, 1.5}, Material::kQuay, wall);
  }
  s.cylinder({-20.0, 58.0, -0.01}, Eigen::Vector3d::UnitZ(), 12.0, 16.0, 96, Material::kHull);
  for (double x = -30.0; x <= 30.0; x += 6.0) {
    s.box({x - 0.2, -R - 24.2, -0.01}, {x + 0.2, -R - 23.8, 5.0}, Material::kPipe);
  }
  for (double z : {4.0, 4.8}) {
    s.cylinder({-30.0, -R - 24.0, z}, Eigen::Vector3d::UnitX(), 0.25, 60.0, 12, Material::kPipe);
  }
  return world;
}

Eigen::Isometry3d earthTHull(const World& world, const VesselMotionConfig& m, double t) {
  if (!world.has_water || world.water_radius > 0) return world.earth_T_hull;
  const double tt = t + m.phase;
  const double heave = m.tide_amplitude * std::sin(2 * M_PI * tt / m.tide_period) +
                       m.heave_amplitude * std::sin(2 * M_PI * tt / m.heave_period);
  const double roll = m.roll_amplitude * std::sin(2 * M_PI * tt / m.roll_period + 0.7);
  const double pitch = m.pitch_amplitude * std::sin(2 * M_PI * tt / m.pitch_period + 1.9);
  // The ship rolls and pitches about its centre at the waterline (the origin of
  // `earth` at rest), not about the marker.
  Eigen::Isometry3d motion = Eigen::Isometry3d::Identity();
  motion.translation() = Eigen::Vector3d(0, 0, heave);
  motion.rotate(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
  return motion * world.earth_T_hull;
}

double waterLevel(const World& world, const VesselMotionConfig& m, double t) {
  if (!world.has_water) return -std::numeric_limits<double>::infinity();
  if (world.water_radius > 0) return world.water_level;
  return world.water_level + m.tide_amplitude * std::sin(2 * M_PI * (t + m.phase) / m.tide_period);
}

common::PointCloud sampleSurface(const WorldPart& part, double spacing, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  common::PointCloud cloud;
  const auto& v = part.mesh.vertices.points;
  const double density = 1.0 / (spacing * spacing);
  double carry = 0.0;
  for (size_t k = 0; k < part.mesh.triangles.size(); ++k) {
    const Eigen::Vector3i& t = part.mesh.triangles[k];
    const Eigen::Vector3d a = v[t[0]].cast<double>(), b = v[t[1]].cast<double>(),
                          c = v[t[2]].cast<double>();
    const Eigen::Vector3d cr = (b - a).cross(c - a);
    const double area = 0.5 * cr.norm();
    if (area <= 0) continue;
    const Eigen::Vector3f normal = (cr / (2 * area)).cast<float>();
    carry += area * density;
    const int count = static_cast<int>(carry);
    carry -= count;
    for (int i = 0; i < count; ++i) {
      double r1 = u01(rng), r2 = u01(rng);
      if (r1 + r2 > 1) {
        r1 = 1 - r1;
        r2 = 1 - r2;
      }
      cloud.points.push_back((a + r1 * (b - a) + r2 * (c - a)).cast<float>());
      cloud.normals.push_back(normal);
    }
  }
  cloud.width = static_cast<uint32_t>(cloud.size());
  cloud.height = 1;
  return cloud;
}

}  // namespace sim
}  // namespace hull_modelling
