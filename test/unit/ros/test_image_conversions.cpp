#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "hull_modelling/ros/image_conversions.h"

using namespace hull_modelling;

TEST(ImageConversions, CameraInfoAndImageMessages) {
  sensor_msgs::CameraInfo info;
  info.width = 4;
  info.height = 2;
  info.distortion_model = "equidistant";
  info.D = {0.1, 0.0, 0.0, 0.0};
  info.K = {400, 0, 1.5, 0, 410, 0.5, 0, 0, 1};
  const frames::CameraModel camera = conversions::fromMsg(info);
  EXPECT_EQ(camera.width, 4u);
  EXPECT_EQ(camera.fy, 410.0);
  EXPECT_EQ(camera.cx, 1.5);
  EXPECT_EQ(camera.model, frames::DistortionModel::kEquidistant);
  info.K[0] = 0.0;
  EXPECT_THROW(conversions::fromMsg(info), std::invalid_argument);

  sensor_msgs::Image image;
  image.width = 2;
  image.height = 1;
  image.encoding = "bgr8";
  image.step = 6;
  image.data = {0, 0, 255, 255, 255, 255};  // red, white
  const frames::GrayImage gray = conversions::grayFromMsg(image);
  ASSERT_EQ(gray.data.size(), 2u);
  EXPECT_EQ(gray.data[0], 76);
  EXPECT_EQ(gray.data[1], 255);
  image.data.pop_back();
  EXPECT_THROW(conversions::grayFromMsg(image), std::invalid_argument);
}

// An rgb8 image as PNG: decoded back, BGR with the same pixels; unknown
// encodings and short buffers are refused.
TEST(ImageConversions, ImagesBecomePngWithTheirPixels) {
  sensor_msgs::Image msg;
  msg.width = 3;
  msg.height = 2;
  msg.encoding = "rgb8";
  msg.step = 9;
  for (uint8_t i = 0; i < 18; ++i) msg.data.push_back(static_cast<uint8_t>(10 * i));
  const std::vector<uint8_t> png = conversions::pngFromMsg(msg);
  const cv::Mat back = cv::imdecode(png, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.type(), CV_8UC3);
  ASSERT_EQ(back.cols, 3);
  ASSERT_EQ(back.rows, 2);
  EXPECT_EQ(back.at<cv::Vec3b>(1, 2)[0], msg.data[17]);  // blue last in rgb8, first in BGR
  EXPECT_EQ(back.at<cv::Vec3b>(1, 2)[2], msg.data[15]);
  sensor_msgs::Image bad = msg;
  bad.encoding = "yuv422";
  EXPECT_THROW(conversions::pngFromMsg(bad), std::invalid_argument);
  bad = msg;
  bad.data.pop_back();
  EXPECT_THROW(conversions::pngFromMsg(bad), std::invalid_argument);
  ros::Time stamp(1000, 5);
  EXPECT_EQ(conversions::footprintImageName(stamp), "images/1000.000000005.png");
}
