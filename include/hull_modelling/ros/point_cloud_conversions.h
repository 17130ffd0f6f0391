#pragma once

#include <sensor_msgs/PointCloud2.h>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace conversions {

/// Decodes any PointCloud2 with float x, y, z into a core cloud, keeping its
/// width x height structure and the ouster-ros fields (see common::decodePoints).
/// NaN or all-zero points stay in place as NaN. Throws common::FormatError with the
/// reason (missing field, sizes that disagree, truncated data).
common::PointCloud fromMsg(const sensor_msgs::PointCloud2& msg);

/// Encodes a core cloud; clouds with lidar attributes use the ouster-ros point
/// layout (point_step 48), others x y z and whichever attributes they have.
void toMsg(const common::PointCloud& cloud, sensor_msgs::PointCloud2* msg);
sensor_msgs::PointCloud2 toMsg(const common::PointCloud& cloud);

}  // namespace conversions
}  // namespace hull_modelling
