#pragma once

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

}  // namespace conversions
}  // namespace hull_modelling
