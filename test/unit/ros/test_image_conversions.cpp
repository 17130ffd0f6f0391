#include <gtest/gtest.h>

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
