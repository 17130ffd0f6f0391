#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "hull_modelling/frames/camera_model.h"

namespace hull_modelling {
namespace conversions {

/// The camera model of a CameraInfo (frames::CameraModel::fromCameraInfo);
/// throws std::invalid_argument for a model or calibration it cannot use.
frames::CameraModel fromMsg(const sensor_msgs::CameraInfo& msg);

/// The grey image of an Image (frames::toGray); throws std::invalid_argument for
/// an unknown encoding or a buffer that disagrees with the size.
frames::GrayImage grayFromMsg(const sensor_msgs::Image& msg);

/// The image as PNG bytes (BGR, grey or 16-bit grey, as its encoding says:
/// mono8, mono16, 8UC1, 16UC1, bgr8, rgb8, bgra8, rgba8); throws
/// std::invalid_argument for another encoding or a buffer shorter than its size.
std::vector<uint8_t> pngFromMsg(const sensor_msgs::Image& msg);

/// "images/<sec>.<nsec>.png": the name (relative to the output folder) under
/// which an image kept for its footprint is saved, offline and by the node.
std::string footprintImageName(const ros::Time& stamp);

/// Writes PNG bytes to `path` atomically (common::writeFileAtomically).
/// Throws common::IoError.
void writePng(const std::string& path, const std::vector<uint8_t>& png);

}  // namespace conversions
}  // namespace hull_modelling
