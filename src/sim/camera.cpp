#include "hull_modelling/sim/camera.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>

namespace hull_modelling {
namespace sim {

namespace {

// ---------------------------------------------------------------------------
// Hashing and noise (all deterministic, no global state).

inline uint32_t scramble(uint32_t h) {
  h ^= h >> 16;
  h *= 0x7feb352dU;
  h ^= h >> 15;
  h *= 0x846ca68bU;
  h ^= h >> 16;
  return h;
}

inline uint32_t hashCell(int32_t x, int32_t y, uint32_t seed) {
  return scramble(static_cast<uint32_t>(x) * 0x8da6b343U + static_cast<uint32_t>(y) * 0xd8163841U +
                  seed * 0xcb1ab31fU);
}

// floor() without the library call (valid well inside the int range).
inline int32_t floorInt(float x) {
  const int32_t i = static_cast<int32_t>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

// Uniform in [0, 1) from the top 24 bits.
inline float unitFloat(uint32_t h) { return static_cast<float>(h >> 8) * (1.0f / 16777216.0f); }

inline float fade(float t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

inline float lerp(float a, float b, float t) { return a + (b - a) * t; }

inline float clamp01(float x) { return std::min(1.0f, std::max(0.0f, x)); }

inline float smoothStep(float e0, float e1, float x) {
  const float t = clamp01((x - e0) / (e1 - e0));
  return t * t * (3.0f - 2.0f * t);
}

// 2-D gradient noise, roughly in [-1, 1], zero at the lattice points.
float gradientNoise(float x, float y, uint32_t seed) {
  static const float kGx[8] = {1.0f, -1.0f, 0.0f, 0.0f, 0.7071f, -0.7071f, 0.7071f, -0.7071f};
  static const float kGy[8] = {0.0f, 0.0f, 1.0f, -1.0f, 0.7071f, 0.7071f, -0.7071f, -0.7071f};
  const int32_t ix = floorInt(x), iy = floorInt(y);
  const float tx = x - static_cast<float>(ix), ty = y - static_cast<float>(iy);
  auto dot = [&](int dx, int dy) -> float {
    const uint32_t g = hashCell(ix + dx, iy + dy, seed) & 7u;
    return kGx[g] * (tx - dx) + kGy[g] * (ty - dy);
  };
  const float sx = fade(tx), sy = fade(ty);
  const float a = lerp(dot(0, 0), dot(1, 0), sx);
  const float b = lerp(dot(0, 1), dot(1, 1), sx);
  return 1.5f * lerp(a, b, sy);
}

// How much of a pattern of this wavelength survives a pixel footprint: all of it
// above four pixels, none below two.
inline float detail(float wavelength, float footprint) {
  if (footprint <= 0.0f) return 1.0f;
  return clamp01(0.5f * (wavelength / footprint - 2.0f));
}

// Fractal sum of octaves from `wavelength` down, halving each time; about [-1, 1].
float fractal(float s, float t, float wavelength, int octaves, float footprint, uint32_t seed) {
  float sum = 0.0f, amplitude = 0.5f;
  for (int i = 0; i < octaves; ++i) {
    const float w = detail(wavelength, footprint);
    if (w <= 0.0f) break;
    sum += w * amplitude * gradientNoise(s / wavelength, t / wavelength, seed + 101u * i);
    wavelength *= 0.5f;
    amplitude *= 0.62f;
  }
  return sum;
}

// Distance from x to the nearest multiple of `period`.
inline float periodicDistance(float x, float period) {
  return std::abs(x - period * static_cast<float>(floorInt(x / period + 0.5f)));
}

// Share of a pixel footprint (a 1-D box) covered by a band of half width
// `half_width` around distance 0.
inline float bandCoverage(float distance, float half_width, float footprint) {
  if (footprint <= 1e-6f) return distance < half_width ? 1.0f : 0.0f;
  const float lo = std::max(distance - 0.5f * footprint, -half_width);
  const float hi = std::min(distance + 0.5f * footprint, half_width);
  return std::max(0.0f, hi - lo) / footprint;
}

// Share of a pixel footprint covered by a disc of `radius` at `distance`.
inline float discCoverage(float distance, float radius, float footprint) {
  if (footprint <= 1e-6f) return distance < radius ? 1.0f : 0.0f;
  const float edge = clamp01((radius - distance) / footprint + 0.5f);
  const float size = std::min(1.0f, 4.0f * radius * radius / (footprint * footprint));
  return edge * size;
}

inline Eigen::Vector3f mixColour(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float t) {
  return a + (b - a) * t;
}

// ---------------------------------------------------------------------------
// Surface patterns. (s, t) are surface coordinates in metres: on a vertical face
// s runs horizontally and t upwards.

struct SteelLook {
  Eigen::Vector3f paint;
  float plate_width = 8.0f;   // weld butts along s
  float plate_height = 2.0f;  // weld seams along t
  float rust = 1.0f;          // amount of rust streaks and spots
  bool vertical = true;       // streaks run down only on vertical faces
};

// A disc at most in each square cell of `cell` metres, present with
// `probability`, of radius r0 + dr u, placed at random within the cell.
struct CellDisc {
  bool present = false;
  float distance = 0.0f;  ///< from (s, t) to its centre
  float radius = 0.0f;
  uint32_t hash = 0;  ///< for more of its random properties
};

CellDisc cellDisc(float s, float t, float cell, uint32_t seed, float probability, float r0,
                  float dr) {
  CellDisc disc;
  const int32_t ci = floorInt(s / cell);
  const int32_t cj = floorInt(t / cell);
  const uint32_t h = hashCell(ci, cj, seed);
  if (!(unitFloat(h) < probability)) return disc;
  const uint32_t h2 = scramble(h);
  disc.present = true;
  disc.hash = h2;
  disc.radius = r0 + dr * unitFloat(h2);
  const float room = cell - 2.2f * disc.radius;
  const float cs = (ci + 0.5f) * cell + room * (unitFloat(scramble(h2)) - 0.5f);
  const float ct = (cj + 0.5f) * cell + room * (unitFloat(scramble(h2 + 1u)) - 0.5f);
  disc.distance = std::sqrt((s - cs) * (s - cs) + (t - ct) * (t - ct));
  return disc;
}

Eigen::Vector3f paintedSteel(const SteelLook& look, float s, float t, float fp, uint32_t seed) {
  const Eigen::Vector3f primer(0.50f, 0.49f, 0.45f);
  const Eigen::Vector3f rust(0.52f, 0.26f, 0.09f);
  const Eigen::Vector3f pit(0.02f, 0.02f, 0.02f);

  // Each plate has its own tone.
  const int32_t pi = floorInt(s / look.plate_width);
  const int32_t pj = floorInt(t / look.plate_height);
  Eigen::Vector3f c = look.paint * (0.85f + 0.3f * unitFloat(hashCell(pi, pj, seed)));

  // Touch-up paint patches with sharp irregular edges.
  {
    // The second octave adds at most 0.55: skip it where it cannot cross the edge.
    const float band = std::max(0.02f, fp / 0.9f);
    float n = gradientNoise(s / 3.0f, t / 3.0f, seed + 11u);
    if (std::abs(n - 0.5f) < 0.55f + band)
      n += 0.5f * gradientNoise(s / 0.9f, t / 0.9f, seed + 12u);
    c = mixColour(c, primer, smoothStep(0.5f - band, 0.5f + band, n));
  }

  // Worn and stained paint in small irregular blotches.
  {
    const float band = std::max(0.03f, fp / 0.15f);
    float n = gradientNoise(s / 0.35f, t / 0.35f, seed + 13u);
    const float fine = detail(0.15f, fp);
    if (fine > 0.0f && std::abs(n - 0.3f) < 0.55f + band)
      n += 0.5f * fine * gradientNoise(s / 0.15f, t / 0.15f, seed + 14u);
    c *= 1.0f - 0.5f * smoothStep(0.3f - band, 0.3f + band, n);
  }

  // Rust streaks running down from the seam above, where a coarse mask allows.
  if (look.vertical && look.rust > 0.0f) {
    const float below = look.plate_height * std::ceil(t / look.plate_height) - t;
    const float source = std::exp(-below / 1.1f);
    const float mask = smoothStep(-0.3f, 0.4f, gradientNoise(s / 6.0f, t / 6.0f, seed + 23u));
    if (source * mask > 0.02f) {
      // Streaks 0.12 m across fade out rather than alias when seen from afar.
      float streak = gradientNoise(s / 0.12f, t / 2.5f, seed + 21u);
      const float fine = detail(0.05f, fp);
      if (fine > 0.0f) streak += 0.5f * fine * gradientNoise(s / 0.05f, t / 1.0f, seed + 22u);
      const float amount =
          look.rust * source * mask * detail(0.12f, fp) * smoothStep(0.05f, 0.55f, streak);
      c = mixColour(c, rust, std::min(1.0f, amount));
    }
  }

  // Spots, at most one per 0.25 m cell: rust blooms, chips showing primer, dark pits.
  if (look.rust > 0.0f) {
    const CellDisc spot = cellDisc(s, t, 0.25f, seed + 31u, 0.65f * look.rust, 0.015f, 0.035f);
    if (spot.present) {
      const float cover = discCoverage(spot.distance, spot.radius, fp);
      if (cover > 0.0f) {
        const uint32_t kind = (spot.hash >> 3) % 3u;
        c = mixColour(c, kind == 0 ? rust : (kind == 1 ? primer : pit), cover);
      }
    }
  }

  // Fine pitting, seen only from close by.
  const float close = detail(0.02f, fp);
  if (look.rust > 0.0f && close > 0.0f) {
    const CellDisc p = cellDisc(s, t, 0.06f, seed + 37u, 0.4f, 0.003f, 0.006f);
    if (p.present) c *= 1.0f - 0.6f * close * discCoverage(p.distance, p.radius, fp);
  }

  // Weld seams on the plate grid: a light bead in a darker heat-affected band.
  {
    const float d =
        std::min(periodicDistance(s, look.plate_width), periodicDistance(t, look.plate_height));
    const float haz = bandCoverage(d, 0.04f, fp);
    if (haz > 0.0f) {
      c = mixColour(c, c * 0.45f, haz);
      const float bead = bandCoverage(d, 0.012f, fp);
      c = mixColour(c, Eigen::Vector3f(0.45f, 0.43f, 0.40f), bead);
    }
  }

  // Grime and paint texture at several scales.
  const float grime = fractal(s, t, 1.2f, 5, fp, seed + 41u);
  return c * (1.0f + 0.7f * grime);
}

// The shell below the waterline as a hull is found in service: antifouling
// paint under a film of slime in ragged patches, and barnacles (a pale shell
// ring round a dark opening, 3 to 9 mm across) in clusters.
Eigen::Vector3f underwaterHull(float s, float t, bool vertical, float fp, uint32_t seed) {
  SteelLook look;
  look.paint = Eigen::Vector3f(0.30f, 0.12f, 0.09f);
  look.rust = 0.3f;
  look.vertical = vertical;
  Eigen::Vector3f c = paintedSteel(look, s, t, fp, seed);
  const Eigen::Vector3f slime(0.22f, 0.24f, 0.12f);
  c = mixColour(c, slime, 0.8f * smoothStep(-0.1f, 0.25f, fractal(s, t, 0.6f, 6, fp, seed + 51u)));
  const float cluster = smoothStep(-0.2f, 0.4f, gradientNoise(s / 0.5f, t / 0.5f, seed + 53u));
  if (cluster > 0.0f && detail(0.006f, fp) > 0.0f) {
    const CellDisc b = cellDisc(s, t, 0.03f, seed + 55u, 0.6f * cluster, 0.0015f, 0.003f);
    if (b.present) {
      const float tone = 0.45f + 0.5f * unitFloat(scramble(b.hash + 2u));  // weathered to fresh
      c = mixColour(c, tone * Eigen::Vector3f(0.75f, 0.72f, 0.62f),
                    discCoverage(b.distance, b.radius, fp));
      c = mixColour(c, Eigen::Vector3f(0.05f, 0.05f, 0.04f),
                    discCoverage(b.distance, 0.4f * b.radius, fp));
    }
  }
  return c;
}

Eigen::Vector3f superstructure(float s, float t, bool vertical, float fp, uint32_t seed) {
  SteelLook look;
  look.paint = Eigen::Vector3f(0.72f, 0.72f, 0.68f);
  look.plate_width = 4.0f;
  look.plate_height = 2.6f;
  look.rust = 0.4f;
  look.vertical = vertical;
  Eigen::Vector3f c = paintedSteel(look, s, t, fp, seed);
  if (vertical) {
    // Windows: 0.9 x 0.8 m every 2 m along, one row per 2.6 m deck.
    const float ds = periodicDistance(s - 1.0f, 2.0f);
    const float dt = periodicDistance(t - 1.6f, 2.6f);
    const float cover = bandCoverage(ds, 0.45f, fp) * bandCoverage(dt, 0.4f, fp);
    c = mixColour(c, Eigen::Vector3f(0.04f, 0.06f, 0.08f), cover);
  }
  return c;
}

Eigen::Vector3f quayWall(const Eigen::Vector3d& p, float s, float t, float fp, uint32_t seed) {
  Eigen::Vector3f c(0.50f, 0.49f, 0.46f);
  // Concrete blocks 2.5 x 1 m in a running bond.
  const int32_t row = floorInt(t / 1.0f);
  const float shifted = s + ((row & 1) ? 1.25f : 0.0f);
  const int32_t col = floorInt(shifted / 2.5f);
  c *= 0.88f + 0.24f * unitFloat(hashCell(col, row, seed + 51u));
  const float joint = std::max(bandCoverage(periodicDistance(t, 1.0f), 0.015f, fp),
                               bandCoverage(periodicDistance(shifted, 2.5f), 0.015f, fp));
  c = mixColour(c, c * 0.35f, joint);
  // Stains and pores.
  c *= 1.0f + 0.4f * fractal(s, t, 2.0f, 7, fp, seed + 52u);
  // Weed and wet stone in the tidal zone just above the still water.
  const float z = static_cast<float>(p.z());
  const float wet = smoothStep(0.6f, 0.2f, z + 0.25f * gradientNoise(s / 0.7f, 0.0f, seed + 53u));
  return mixColour(c, Eigen::Vector3f(0.10f, 0.13f, 0.07f), wet);
}

Eigen::Vector3f ground(const Eigen::Vector3d& p, float s, float t, float fp, uint32_t seed) {
  if (p.z() < -2.0) {
    // Seabed: sand with ripples.
    Eigen::Vector3f c(0.46f, 0.41f, 0.31f);
    const float ripple =
        std::sin(6.2832f * (s + 0.3f * gradientNoise(s / 3.0f, t / 3.0f, seed)) / 0.6f) *
        detail(0.6f, fp);
    return c * (1.0f + 0.12f * ripple + 0.4f * fractal(s, t, 3.0f, 7, fp, seed + 61u));
  }
  // Asphalt with gravel.
  Eigen::Vector3f c(0.24f, 0.24f, 0.23f);
  c *= 1.0f + 0.5f * fractal(s, t, 4.0f, 8, fp, seed + 62u);
  const float cell = 0.05f;
  if (detail(cell, fp) > 0.0f) {
    const uint32_t h = hashCell(floorInt(s / cell), floorInt(t / cell), seed + 63u);
    c *= 1.0f + 0.35f * detail(cell, fp) * (unitFloat(h) - 0.5f);
  }
  return c;
}

}  // namespace

Eigen::Vector3f surfaceAlbedo(Material material, const Eigen::Vector3d& point,
                              const Eigen::Vector3d& normal, double footprint, uint32_t seed) {
  // Planar projection along the dominant axis of the normal.
  const double ax = std::abs(normal.x()), ay = std::abs(normal.y()), az = std::abs(normal.z());
  float s, t;
  bool vertical = true;
  if (az >= ax && az >= ay) {
    s = static_cast<float>(point.x());
    t = static_cast<float>(point.y());
    vertical = false;
  } else if (ay >= ax) {
    s = static_cast<float>(point.x());
    t = static_cast<float>(point.z());
  } else {
    s = static_cast<float>(point.y()) + 1000.0f;  // a different stretch of pattern
    t = static_cast<float>(point.z());
  }
  const float fp = static_cast<float>(std::max(0.0, footprint));
  SteelLook look;
  look.vertical = vertical;
  switch (material) {
    case Material::kHull:
      // Offset so that no weld seams cross behind the marker at the origin of `hull`.
      look.paint = Eigen::Vector3f(0.12f, 0.14f, 0.17f);
      return paintedSteel(look, s + 3.0f, t + 0.7f, fp, seed);
    case Material::kUnderwaterHull:
      // The same plates and seams as above the water.
      return underwaterHull(s + 3.0f, t + 0.7f, vertical, fp, seed);
    case Material::kDeck:
      look.paint = Eigen::Vector3f(0.17f, 0.25f, 0.19f);
      look.rust = 0.6f;
      return paintedSteel(look, s, t, fp, seed + 1000u);
    case Material::kSuperstructure:
      return superstructure(s, t, vertical, fp, seed + 2000u);
    case Material::kFunnel:
      look.paint = Eigen::Vector3f(0.55f, 0.10f, 0.07f);
      look.plate_width = 2.0f;
      look.rust = 0.3f;
      return paintedSteel(look, s, t, fp, seed + 3000u);
    case Material::kAppendage: {
      Eigen::Vector3f c(0.30f, 0.23f, 0.13f);
      return c * (1.0f + 0.6f * fractal(s, t, 0.8f, 6, fp, seed + 4000u));
    }
    case Material::kQuay:
      return quayWall(point, s, t, fp, seed + 5000u);
    case Material::kGround:
      return ground(point, s, t, fp, seed + 6000u);
    case Material::kStair: {
      Eigen::Vector3f c(0.55f, 0.56f, 0.58f);
      const float bar = bandCoverage(periodicDistance(s, 0.03f), 0.004f, fp);
      c = mixColour(c, c * 0.3f, bar);
      return c * (1.0f + 0.3f * fractal(s, t, 0.5f, 4, fp, seed + 7000u));
    }
    case Material::kPipe:
      look.paint = Eigen::Vector3f(0.62f, 0.54f, 0.16f);
      look.plate_width = 6.0f;
      look.plate_height = 1.0e4f;
      look.rust = 0.5f;
      return paintedSteel(look, s, t, fp, seed + 8000u);
    case Material::kMarker:
      return Eigen::Vector3f::Constant(0.85f);
    case Material::kWater:
      return Eigen::Vector3f(0.02f, 0.07f, 0.09f);
  }
  return Eigen::Vector3f::Constant(0.5f);
}

// ---------------------------------------------------------------------------

CameraIntrinsics CameraConfig::intrinsics() const {
  CameraIntrinsics in;
  in.width = static_cast<uint32_t>(width);
  in.height = static_cast<uint32_t>(height);
  in.d.assign(5, 0.0);
  in.k = {fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0};
  in.r = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  in.p = {fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return in;
}

frames::CameraModel CameraConfig::model() const {
  frames::CameraModel m;
  m.width = static_cast<uint32_t>(width);
  m.height = static_cast<uint32_t>(height);
  m.fx = fx;
  m.fy = fy;
  m.cx = cx;
  m.cy = cy;
  return m;
}

double CameraConfig::horizontalFov() const { return 2.0 * std::atan2(0.5 * width, fx); }

MarkerPattern::MarkerPattern(const Marker& marker) {
  if (marker.family != "tag36h11") {
    throw std::invalid_argument("camera: unsupported marker family '" + marker.family +
                                "' (only tag36h11)");
  }
  if (!(marker.size > 0.0)) throw std::invalid_argument("camera: marker size must be positive");
  apriltag_family_t* family = tag36h11_create();
  if (marker.id < 0 || static_cast<uint32_t>(marker.id) >= family->ncodes) {
    const uint32_t n = family->ncodes;
    tag36h11_destroy(family);
    throw std::invalid_argument("camera: marker id " + std::to_string(marker.id) +
                                " outside tag36h11's 0.." + std::to_string(n - 1));
  }
  image_u8_t* image = apriltag_to_image(family, marker.id);
  cells_ = family->total_width;
  cell_size_ = marker.size / family->width_at_border;
  black_.resize(static_cast<size_t>(cells_) * cells_);
  for (int row = 0; row < cells_; ++row) {
    for (int col = 0; col < cells_; ++col)
      black_[row * cells_ + col] = image->buf[row * image->stride + col] < 128 ? 1 : 0;
  }
  image_u8_destroy(image);
  tag36h11_destroy(family);
  tag_T_hull_ = marker.hull_T_tag.inverse();
}

bool MarkerPattern::isBlack(double x, double y) const {
  const double half = 0.5 * cells_;
  const int col = static_cast<int>(std::floor(x / cell_size_ + half));
  const int row = static_cast<int>(std::floor(y / cell_size_ + half));
  if (col < 0 || row < 0 || col >= cells_ || row >= cells_) return false;
  return black_[row * cells_ + col] != 0;
}

// ---------------------------------------------------------------------------

namespace {

constexpr float kTagBlack = 0.03f;
constexpr float kTagWhite = 0.85f;
constexpr int kToneSteps = 4096;

constexpr int kNormalBits = 16;

// Standard normal numbers by Box-Muller from a fixed stream; looked up by hash.
std::vector<float> makeNormalTable() {
  std::vector<float> table(1u << kNormalBits);
  for (uint32_t i = 0; i < table.size(); i += 2) {
    const float u1 = (static_cast<float>(scramble(2 * i + 1) >> 8) + 0.5f) * (1.0f / 16777216.0f);
    const float u2 = static_cast<float>(scramble(2 * i + 2) >> 8) * (1.0f / 16777216.0f);
    const float r = std::sqrt(-2.0f * std::log(u1));
    table[i] = r * std::cos(6.2831853f * u2);
    table[i + 1] = r * std::sin(6.2831853f * u2);
  }
  return table;
}

const std::vector<float>& normalTable() {
  static const std::vector<float> table = makeNormalTable();
  return table;
}

// A standard normal number for (pixel, channel, seed).
inline float gaussian(const std::vector<float>& table, uint32_t pixel, uint32_t channel,
                      uint32_t seed) {
  const uint32_t h = scramble(scramble(pixel * 4u + channel) ^ (seed * 0x9e3779b9U + 0x7f4a7c15U));
  return table[h >> (32 - kNormalBits)];
}

inline uint8_t toByte(float value) {
  return static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, value)) + 0.5f);
}

// Unnormalized normal of a triangle of a part, in the part's frame.
Eigen::Vector3d triangleNormal(const WorldPart& part, uint32_t triangle) {
  if (triangle >= part.mesh.triangles.size()) return Eigen::Vector3d::UnitZ();
  const Eigen::Vector3i& tri = part.mesh.triangles[triangle];
  const auto& v = part.mesh.vertices.points;
  return (v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]).cast<double>();
}

}  // namespace

CameraRenderer::CameraRenderer(const RayCaster& caster, const CameraConfig& config)
    : caster_(caster), config_(config), marker_(caster.world().marker) {
  if (config_.width <= 0 || config_.height <= 0)
    throw std::invalid_argument("camera: image size must be positive");
  if (!(config_.fx > 0.0) || !(config_.fy > 0.0))
    throw std::invalid_argument("camera: focal lengths must be positive");
  if (config_.encoding != "mono8" && config_.encoding != "rgb8")
    throw std::invalid_argument("camera: encoding must be mono8 or rgb8, not '" + config_.encoding +
                                "'");
  sun_ = config_.sun_direction.normalized();
  tone_.resize(kToneSteps + 1);
  for (int i = 0; i <= kToneSteps; ++i)
    tone_[i] = 255.0f * static_cast<float>(std::pow(double(i) / kToneSteps, 1.0 / config_.gamma));
}

Eigen::Vector3d CameraRenderer::pixelRay(double u, double v) const {
  return Eigen::Vector3d((u - config_.cx) / config_.fx, (v - config_.cy) / config_.fy, 1.0)
      .normalized();
}

bool CameraRenderer::project(const Eigen::Vector3d& p, Eigen::Vector2d* uv) const {
  if (p.z() <= 1e-9) return false;
  *uv = Eigen::Vector2d(config_.fx * p.x() / p.z() + config_.cx,
                        config_.fy * p.y() / p.z() + config_.cy);
  return true;
}

float CameraRenderer::toneValue(float linear) const {
  const float x = clamp01(static_cast<float>(config_.exposure) * linear) * kToneSteps;
  const int i = std::min(kToneSteps - 1, static_cast<int>(x));
  return lerp(tone_[i], tone_[i + 1], x - i);
}

uint8_t CameraRenderer::toneMap(double linear) const {
  return toByte(toneValue(static_cast<float>(linear)));
}

Eigen::Vector3f CameraRenderer::sky(const Eigen::Vector3d& direction) const {
  const float e = static_cast<float>(std::sqrt(std::max(0.0, direction.z())));
  return mixColour(config_.sky_horizon.cast<float>(), config_.sky_zenith.cast<float>(), e);
}

Eigen::Vector3f CameraRenderer::background(const Eigen::Vector3d& direction) const {
  return config_.underwater ? Eigen::Vector3f(config_.water_colour.cast<float>()) : sky(direction);
}

Eigen::Vector3f CameraRenderer::shade(const RayHit& hit, const Eigen::Vector3d& direction,
                                      const Eigen::Vector3f& albedo) const {
  const float d = static_cast<float>(hit.distance);
  if (!config_.underwater) {
    if (hit.material == Material::kWater) {
      // Dark water body plus the sky reflected by Fresnel's law (Schlick).
      const float cos_i = static_cast<float>(std::abs(direction.z()));
      const float fresnel = 0.02f + 0.98f * std::pow(1.0f - cos_i, 5.0f);
      const Eigen::Vector3d mirrored(direction.x(), direction.y(), std::abs(direction.z()));
      return mixColour(config_.water_body.cast<float>(), sky(mirrored), fresnel);
    }
    const float lambert = static_cast<float>(std::max(0.0, hit.normal.dot(sun_)));
    const float ambient = static_cast<float>(config_.ambient);
    return albedo * (ambient + (1.0f - ambient) * lambert);
  }
  const Eigen::Vector3f c = (config_.turbidity * config_.attenuation).cast<float>().cwiseMax(0.0f);
  const Eigen::Vector3f transmit = (-c * d).array().exp().matrix();
  const Eigen::Vector3f veil = config_.water_colour.cast<float>();
  Eigen::Vector3f direct;
  if (hit.material == Material::kWater) {
    // The surface from below: Snell's window of sky light, mirrored water outside.
    const bool window = std::abs(direction.z()) > 0.66;  // within 48.6 deg of vertical
    direct = window ? Eigen::Vector3f(0.8f * config_.sky_zenith.cast<float>()) : veil;
  } else {
    const float cos_i = static_cast<float>(std::max(0.0, -hit.normal.dot(direction)));
    const float near = static_cast<float>(config_.lamp_near);
    const float lamp =
        static_cast<float>(config_.lamp_power) * cos_i / std::max(d * d, near * near);
    // The lamp's light travels the distance twice; the downwelling light once.
    direct = albedo.cwiseProduct(
        lamp * transmit + Eigen::Vector3f::Constant(static_cast<float>(config_.downwelling)));
  }
  return direct.cwiseProduct(transmit) + veil.cwiseProduct(Eigen::Vector3f::Ones() - transmit);
}

Eigen::Vector3d CameraRenderer::localNormal(const RayHit& hit) const {
  if (hit.material == Material::kWater) return Eigen::Vector3d::UnitZ();
  const World& world = caster_.world();
  return triangleNormal(hit.on_structure ? world.structure : world.surroundings, hit.triangle);
}

Eigen::Vector3f CameraRenderer::radiance(const Eigen::Vector3d& origin,
                                         const Eigen::Vector3d& direction) const {
  const RayHit hit =
      caster_.cast(origin, direction, config_.min_range, config_.max_range, WaterMode::kStop);
  if (!hit.hit) return background(direction);
  Eigen::Vector3f albedo;
  if (hit.material == Material::kMarker && hit.on_structure) {
    const Eigen::Vector3d q = marker_.tagTHull() * hit.local_point;
    albedo.setConstant(marker_.isBlack(q.x(), q.y()) ? kTagBlack : kTagWhite);
  } else {
    albedo =
        surfaceAlbedo(hit.material, hit.local_point, localNormal(hit), 0.0, config_.texture_seed);
  }
  return shade(hit, direction, albedo);
}

float CameraRenderer::markerAlbedo(const RayHit& hit, const Eigen::Vector3d& origin,
                                   const Eigen::Matrix3d& earth_R_optical, double u,
                                   double v) const {
  const int n = std::max(1, config_.marker_supersampling);
  const Eigen::Vector3d centre = marker_.tagTHull() * hit.local_point;
  if (n == 1) return marker_.isBlack(centre.x(), centre.y()) ? kTagBlack : kTagWhite;
  // Tag coordinates half a pixel right and down give the local map pixel -> tag.
  auto tagPoint = [&](double du, double dv, Eigen::Vector3d* q) -> bool {
    const RayHit h = caster_.cast(origin, earth_R_optical * pixelRay(u + du, v + dv),
                                  config_.min_range, config_.max_range, WaterMode::kStop);
    if (!h.hit || h.material != Material::kMarker || !h.on_structure) return false;
    *q = marker_.tagTHull() * h.local_point;
    return true;
  };
  Eigen::Vector3d qu, qv;
  if (!tagPoint(0.5, 0.0, &qu) || !tagPoint(0.0, 0.5, &qv))
    return marker_.isBlack(centre.x(), centre.y()) ? kTagBlack : kTagWhite;
  const Eigen::Vector2d du = 2.0 * (qu - centre).head<2>();
  const Eigen::Vector2d dv = 2.0 * (qv - centre).head<2>();
  int black = 0;
  for (int j = 0; j < n; ++j) {
    const double b = (j + 0.5) / n - 0.5;
    for (int i = 0; i < n; ++i) {
      const double a = (i + 0.5) / n - 0.5;
      const Eigen::Vector2d q = centre.head<2>() + a * du + b * dv;
      black += marker_.isBlack(q.x(), q.y()) ? 1 : 0;
    }
  }
  const float share = static_cast<float>(black) / (n * n);
  return lerp(kTagWhite, kTagBlack, share);
}

void CameraRenderer::renderRows(const Eigen::Isometry3d& earth_T_optical, uint32_t seed, int first,
                                int stride, CameraImage* image) const {
  const Eigen::Matrix3d rotation = earth_T_optical.linear();
  const Eigen::Vector3d origin = earth_T_optical.translation();
  const bool rgb = image->channels() == 3;
  const float sigma = static_cast<float>(std::max(0.0, config_.noise_sigma));
  const double f = 0.5 * (config_.fx + config_.fy);
  const std::vector<float>& normals = normalTable();
  for (int v = first; v < config_.height; v += stride) {
    uint8_t* row = image->data.data() + static_cast<size_t>(v) * image->step;
    for (int u = 0; u < config_.width; ++u) {
      const Eigen::Vector3d ray = pixelRay(u, v);
      const Eigen::Vector3d direction = rotation * ray;
      const RayHit hit =
          caster_.cast(origin, direction, config_.min_range, config_.max_range, WaterMode::kStop);
      Eigen::Vector3f colour;
      if (!hit.hit) {
        colour = background(direction);
      } else if (hit.material == Material::kMarker && hit.on_structure) {
        colour = shade(hit, direction,
                       Eigen::Vector3f::Constant(markerAlbedo(hit, origin, rotation, u, v)));
      } else {
        // Metres per pixel on the surface, stretched by the incidence angle.
        const double slant = std::max(0.25, std::abs(hit.normal.dot(direction)));
        const double footprint = hit.distance * ray.z() / (f * slant);
        colour = shade(hit, direction,
                       surfaceAlbedo(hit.material, hit.local_point, localNormal(hit), footprint,
                                     config_.texture_seed));
      }
      const uint32_t pixel = static_cast<uint32_t>(v) * config_.width + u;
      if (rgb) {
        for (int k = 0; k < 3; ++k) {
          row[3 * u + k] = toByte(toneValue(colour[k]) + sigma * gaussian(normals, pixel, k, seed));
        }
      } else {
        const float grey = 0.299f * colour[0] + 0.587f * colour[1] + 0.114f * colour[2];
        row[u] = toByte(toneValue(grey) + sigma * gaussian(normals, pixel, 0, seed));
      }
    }
  }
}

CameraImage CameraRenderer::render(const Eigen::Isometry3d& earth_T_camera_optical,
                                   uint32_t seed) const {
  CameraImage image;
  image.width = static_cast<uint32_t>(config_.width);
  image.height = static_cast<uint32_t>(config_.height);
  image.encoding = config_.encoding;
  image.step = image.width * static_cast<uint32_t>(image.channels());
  image.data.assign(static_cast<size_t>(image.step) * image.height, 0);
  const int threads = std::max(1, std::min(config_.threads, config_.height));
  if (threads == 1) {
    renderRows(earth_T_camera_optical, seed, 0, 1, &image);
    return image;
  }
  std::vector<std::thread> workers;
  for (int k = 1; k < threads; ++k) {
    workers.emplace_back([this, &earth_T_camera_optical, seed, k, threads, &image]() {
      renderRows(earth_T_camera_optical, seed, k, threads, &image);
    });
  }
  renderRows(earth_T_camera_optical, seed, 0, threads, &image);
  for (std::thread& w : workers) w.join();
  return image;
}

Eigen::Isometry3d opticalLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                                const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(up).normalized();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << x, z.cross(x), z;
  pose.translation() = eye;
  return pose;
}

}  // namespace sim
}  // namespace hull_modelling
