#pragma once

// The tracked features of monocular odometry as PointCloud2 with float32 fields
// x y z u v (a point in the camera optical frame, its pixel): what
// mono_odometry publishes and sonar_camera_scale reads, the shape a monocular
// SLAM system can be bridged to.

#include <string>
#include <vector>

#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/fusion/mono_odometry.h"

namespace hull_modelling {
namespace conversions {

/// The features, their points times `scale`.
inline sensor_msgs::PointCloud2 featuresToMsg(const std_msgs::Header& header,
                                              const std::vector<fusion::TrackedFeature>& features,
                                              double scale = 1.0) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header = header;
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(
      5, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32, "z", 1,
      sensor_msgs::PointField::FLOAT32, "u", 1, sensor_msgs::PointField::FLOAT32, "v", 1,
      sensor_msgs::PointField::FLOAT32);
  modifier.resize(features.size());
  sensor_msgs::PointCloud2Iterator<float> x(cloud, "x"), u(cloud, "u");
  for (const fusion::TrackedFeature& f : features) {
    for (int i = 0; i < 3; ++i) x[i] = static_cast<float>(scale * f.point[i]);
    u[0] = static_cast<float>(f.pixel.x());
    u[1] = static_cast<float>(f.pixel.y());
    ++x;
    ++u;
  }
  return cloud;
}

/// The finite features of a cloud with float32 x y z u v (other fields are
/// ignored). Throws common::FormatError for a missing field or short data.
inline std::vector<fusion::TrackedFeature> featuresFromMsg(const sensor_msgs::PointCloud2& cloud) {
  for (const char* name : {"x", "y", "z", "u", "v"}) {
    bool found = false;
    for (const sensor_msgs::PointField& f : cloud.fields) {
      found = found || (f.name == name && f.datatype == sensor_msgs::PointField::FLOAT32);
    }
    if (!found) throw common::FormatError(std::string("features without float32 field ") + name);
  }
  if (cloud.data.size() < static_cast<size_t>(cloud.row_step) * cloud.height ||
      cloud.row_step < static_cast<size_t>(cloud.point_step) * cloud.width) {
    throw common::FormatError("features: data shorter than width x height");
  }
  std::vector<fusion::TrackedFeature> out;
  out.reserve(static_cast<size_t>(cloud.width) * cloud.height);
  sensor_msgs::PointCloud2ConstIterator<float> x(cloud, "x"), u(cloud, "u");
  for (; x != x.end(); ++x, ++u) {
    fusion::TrackedFeature f;
    f.point = Eigen::Vector3d(x[0], x[1], x[2]);
    f.pixel = Eigen::Vector2d(u[0], u[1]);
    if (f.point.allFinite() && f.pixel.allFinite()) out.push_back(f);
  }
  return out;
}

}  // namespace conversions
}  // namespace hull_modelling
