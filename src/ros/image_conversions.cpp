#include "hull_modelling/ros/image_conversions.h"

#include <cstdio>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hull_modelling/common/atomic_file.h"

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

namespace {

/// The image as a PNG-ready matrix (BGR, grey, or 16-bit grey).
cv::Mat toMat(const sensor_msgs::Image& msg) {
  int type = 0, convert = -1;
  const std::string& e = msg.encoding;
  if (e == "mono8" || e == "8UC1") {
    type = CV_8UC1;
  } else if (e == "mono16" || e == "16UC1") {
    type = CV_16UC1;
  } else if (e == "bgr8") {
    type = CV_8UC3;
  } else if (e == "rgb8") {
    type = CV_8UC3;
    convert = cv::COLOR_RGB2BGR;
  } else if (e == "bgra8") {
    type = CV_8UC4;
    convert = cv::COLOR_BGRA2BGR;
  } else if (e == "rgba8") {
    type = CV_8UC4;
    convert = cv::COLOR_RGBA2BGR;
  } else {
    throw std::invalid_argument("unsupported image encoding '" + e + "'");
  }
  const size_t row = static_cast<size_t>(msg.width) * CV_ELEM_SIZE(type);
  if (msg.width == 0 || msg.height == 0 || msg.step < row ||
      msg.data.size() < static_cast<size_t>(msg.height) * msg.step) {
    throw std::invalid_argument("image buffer shorter than its size says");
  }
  const cv::Mat view(static_cast<int>(msg.height), static_cast<int>(msg.width), type,
                     const_cast<uint8_t*>(msg.data.data()), msg.step);
  cv::Mat out;
  if (convert >= 0) {
    cv::cvtColor(view, out, convert);
  } else {
    out = view.clone();
  }
  if (type == CV_16UC1 && msg.is_bigendian) {
    for (int v = 0; v < out.rows; ++v) {
      uint16_t* p = out.ptr<uint16_t>(v);
      for (int u = 0; u < out.cols; ++u) p[u] = static_cast<uint16_t>((p[u] >> 8) | (p[u] << 8));
    }
  }
  return out;
}

}  // namespace

std::vector<uint8_t> pngFromMsg(const sensor_msgs::Image& msg) {
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", toMat(msg), png)) {
    throw std::invalid_argument("the image cannot be encoded as PNG");
  }
  return png;
}

std::string footprintImageName(const ros::Time& stamp) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "images/%u.%09u.png", stamp.sec, stamp.nsec);
  return buf;
}

void writePng(const std::string& path, const std::vector<uint8_t>& png) {
  common::writeFileAtomically(path, [&](std::ostream& out) {
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  });
}

}  // namespace conversions
}  // namespace hull_modelling
