#pragma once

// Fiducial marker detection: AprilTag families through libapriltag and ArUco
// dictionaries through OpenCV's aruco module, reported in one convention.

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/frames/camera_model.h"

namespace hull_modelling {
namespace frames {

/// Whether a family name is an AprilTag family of libapriltag (tag36h11, tag25h9,
/// tag16h5, tagCircle21h7, tagCircle49h12, tagStandard41h12, tagStandard52h13,
/// tagCustom48h12) or an ArUco dictionary of OpenCV (DICT_4X4_50 ...
/// DICT_ARUCO_ORIGINAL, DICT_APRILTAG_36h11; case does not matter). Throws
/// std::invalid_argument for any other name.
bool isAprilTagFamily(const std::string& family);

struct DetectorConfig {
  /// The families to look for (every marker of the bundle names one).
  std::vector<std::string> families = {"tag36h11"};
  double decimation = 2.0;   ///< libapriltag quad_decimate (1 = full resolution)
  double blur = 0.0;         ///< libapriltag quad_sigma: Gaussian blur, px (0 = none)
  bool refine_edges = true;  ///< libapriltag refine_edges; ArUco sub-pixel corners
  double sharpening = 0.25;  ///< libapriltag decode_sharpening
  int max_hamming = 2;       ///< corrected bits accepted by libapriltag (0-3)
  int threads = 1;           ///< libapriltag worker threads
  /// libapriltag min_white_black_diff: regions whose grey levels span less are
  /// not segmented (its default 5 also segments faint texture, at a cost in
  /// time; lower it for a dim, low-contrast underwater view).
  int min_contrast = 25;
  double min_decision_margin = 0.0;  ///< AprilTag detections below it are dropped
  /// Each corner again from lines fitted to the sub-pixel edge points along the
  /// sides of the square (see refineCorners).
  bool corner_refinement = true;
  /// Gamma of the camera's grey levels, undone by the corner refinement (2.2
  /// for the sRGB-like curve of most cameras; 1 for a linear machine-vision camera).
  double gamma = 2.2;

  /// The first parameter that cannot work, or an empty string.
  std::string check() const;
};

/// A detected marker. Corners are raw image pixels in the ROS/OpenCV convention
/// (libapriltag's half-pixel offset removed), in the order of the tag frame
/// (x right, y down as seen from the front, z into the surface; side s):
/// (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2), i.e. bottom left, bottom
/// right, top right, top left: counter-clockwise as the image is displayed.
struct MarkerDetection {
  std::string family;
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners;
  int hamming = 0;               ///< corrected bits (ArUco: 0)
  double decision_margin = 0.0;  ///< libapriltag's; ArUco: 0
};

/// Moves the corners of a detected square onto the intersections of lines fitted
/// to sub-pixel edge points along its four sides (every 2 px, at most 40, where the area
/// under the intensity profile across the side puts the step between the black
/// ring and the white border, in linear intensity: grey levels ^ gamma). Sides shorter than 8 px,
/// or a corner that would move by more than a pixel (or 5 % of the side), keep
/// the corners as they were. Returns whether they were refined.
bool refineCorners(const GrayImage& image, std::array<Eigen::Vector2d, 4>* corners,
                   double gamma = 2.2);

class MarkerDetector {
 public:
  /// Throws std::invalid_argument for a bad configuration or family.
  explicit MarkerDetector(const DetectorConfig& config);
  ~MarkerDetector();
  MarkerDetector(const MarkerDetector&) = delete;
  MarkerDetector& operator=(const MarkerDetector&) = delete;

  std::vector<MarkerDetection> detect(const GrayImage& image);
  const DetectorConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace frames
}  // namespace hull_modelling
