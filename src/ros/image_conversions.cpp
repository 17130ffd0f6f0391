#include "hull_modelling/ros/image_conversions.h"

namespace hull_modelling {
namespace conversions {

frames::CameraModel fromMsg(const sensor_msgs::CameraInfo& msg) {
  return frames::CameraModel::fromCameraInfo(msg.width, msg.height, msg.distortion_model, msg.D,
                                             msg.K.data());
}

frames::GrayImage grayFromMsg(const sensor_msgs::Image& msg) {
  return frames::toGray(msg.width, msg.height, msg.encoding, msg.step, msg.data.data(),
                        msg.data.size(), msg.is_bigendian);
}

}  // namespace conversions
}  // namespace hull_modelling
