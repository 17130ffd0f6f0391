#pragma once

// Synthetic inspection worlds with exact geometry: a moored ship or a storage tank.
//
// Frames: the inspected structure is built in the `hull` frame, whose origin is the
// centre of the reference AprilTag and whose axes are the structure's own (ship: x
// towards the bow, y to port, z up). The surroundings (quay, ground, water) are
// fixed to the earth; `earth` is the frame they are built in, and the structure's
// pose in it moves with the tide and the waves (see VesselMotion).

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace sim {

enum class Material : uint8_t {
  kHull = 0,        ///< shell plating of the ship, or the tank wall
  kDeck,            ///< deck or tank roof
  kSuperstructure,  ///< deck house
  kFunnel,
  kAppendage,  ///< bilge keels, anodes, propeller and rudder
  kQuay,
  kGround,
  kStair,
  kPipe,
  kMarker,  ///< the reference AprilTag plate
  kWater,   ///< only reported by ray casting, never part of a mesh
  /// The ship's shell below the waterline: antifouling paint under slime and
  /// barnacles (what the AUV's camera sees).
  kUnderwaterHull,
};
const char* materialName(Material m);
/// Diffuse LiDAR reflectivity in [0, 1] of each material.
float materialReflectivity(Material m);

/// A rigid set of triangles with one material per triangle.
struct WorldPart {
  common::TriangleMesh mesh;
  std::vector<Material> materials;

  size_t triangleCount() const { return mesh.triangles.size(); }
  double area() const;
};

/// The reference marker: an AprilTag plate on the structure.
struct Marker {
  std::string family = "tag36h11";
  int id = 0;
  double size = 0.4;  ///< side of the black square, metres
  /// Pose of the tag in `hull`, in libapriltag's convention: origin at the tag
  /// centre, x to the right and y down as seen from the front, z into the surface.
  Eigen::Isometry3d hull_T_tag = Eigen::Isometry3d::Identity();
};

struct World {
  std::string name;        ///< "hull" or "tank"
  WorldPart structure;     ///< in the `hull` frame
  WorldPart surroundings;  ///< in the `earth` frame
  Marker marker;
  /// Pose of `hull` in `earth` at rest (no tide, no waves).
  Eigen::Isometry3d earth_T_hull = Eigen::Isometry3d::Identity();
  bool has_water = false;
  double water_level = 0.0;  ///< still-water height in `earth` (before the tide)
  /// Water confined to the vertical cylinder of this radius (m) about
  /// `water_centre` (x, y in `earth`), such as a flooded tank's interior; 0: the
  /// water surface extends everywhere. Confined water has no tide, and the
  /// structure around it does not float.
  double water_radius = 0.0;
  Eigen::Vector2d water_centre = Eigen::Vector2d::Zero();
  /// Bounding box of the structure in `hull`.
  Eigen::AlignedBox3d structure_box;
  /// Hull world: the quay across the basin, this far (m) from the starboard side,
  /// its top at this height in `earth`. 0 when there is none.
  double far_quay_distance = 0.0;
  double far_quay_height = 0.0;
};

struct HullWorldConfig {
  double length = 80.0;             ///< overall length, m (60-100)
  double beam = 14.0;               ///< breadth, m
  double draught = 5.0;             ///< depth of the keel below the waterline, m
  double freeboard = 4.0;           ///< deck height above the waterline, m
  double fullness = 4.0;            ///< waterline exponent: 2 is a Wigley hull, larger is fuller
  int stations = 160;               ///< mesh resolution along the length
  int levels = 40;                  ///< mesh resolution from keel to deck
  double quay_gap = 1.5;            ///< fender gap between the port side and the quay wall, m
  double quay_height = 2.5;         ///< quay top above the still water, m
  double far_quay_distance = 45.0;  ///< the quay across the basin, from the starboard side, m
  double water_depth = 12.0;        ///< seabed below the still water, m
  int marker_id = 0;
  double marker_size = 0.4;    ///< m, side of the black square
  double marker_x = 28.0;      ///< along the ship, m from midships (near the bow, seen first)
  double marker_height = 1.5;  ///< above the waterline, m (on the starboard side)
};

struct TankWorldConfig {
  double radius = 15.0;
  double height = 20.0;
  int segments = 180;  ///< around the circumference
  int marker_id = 0;
  double marker_size = 0.4;      ///< m, side of the black square
  double marker_azimuth = 0.35;  ///< angle around the tank axis, rad (near the take-off)
  double marker_height = 1.5;    ///< above the ground, m
  /// Water inside the tank up to this height above the ground, m; 0 leaves the
  /// tank dry. The water ends at the inner side of the wall: nothing outside the
  /// tank sees it.
  double fill_level = 0.0;
  /// The fill level of the AUV scenario's tank (makeWorld), m; the other
  /// scenarios' tank has `fill_level`.
  double auv_fill_level = 16.0;
};

World makeHullWorld(const HullWorldConfig& config = HullWorldConfig());
/// Half-breadth of the shell (m) at x from midships and z above the waterline,
/// in ship axes; 0 beyond the ends and below the keel.
double hullHalfBreadth(const HullWorldConfig& config, double x, double z);
World makeTankWorld(const TankWorldConfig& config = TankWorldConfig());

/// Slow tide and wave-induced motion of a floating structure.
struct VesselMotionConfig {
  double tide_amplitude = 0.3;  ///< m
  double tide_period = 3600.0;  ///< s (a quarter of a 12.4 h tide is still almost linear)
  double heave_amplitude = 0.05;
  double heave_period = 7.0;
  double roll_amplitude = 0.01;  ///< rad
  double roll_period = 9.0;
  double pitch_amplitude = 0.003;
  double pitch_period = 6.0;
  double phase = 0.0;  ///< s, shifts every oscillation

  /// A calm harbour: the ship rises with the tide only (no heave, roll or pitch).
  void stopWaves() { heave_amplitude = roll_amplitude = pitch_amplitude = 0.0; }
};

/// Pose of `hull` in `earth` at time t (s). A world without water, or with
/// confined water only (World::water_radius), never moves.
Eigen::Isometry3d earthTHull(const World& world, const VesselMotionConfig& motion, double t);
/// Height of the water surface in `earth` at time t (still water plus tide).
double waterLevel(const World& world, const VesselMotionConfig& motion, double t);

/// Uniformly spaced samples of the structure's surface (about one per spacing^2),
/// with normals, in `hull`. Deterministic for a given seed.
common::PointCloud sampleSurface(const WorldPart& part, double spacing, uint32_t seed = 1);

}  // namespace sim
}  // namespace hull_modelling
