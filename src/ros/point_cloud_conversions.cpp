#include "hull_modelling/ros/point_cloud_conversions.h"

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/point_fields.h"

namespace hull_modelling {
namespace conversions {

common::PointCloud fromMsg(const sensor_msgs::PointCloud2& msg) {
  const std::string what = "PointCloud2 (frame '" + msg.header.frame_id + "')";
  common::PointLayout layout;
  layout.point_step = msg.point_step;
  layout.big_endian = msg.is_bigendian;
  for (const sensor_msgs::PointField& f : msg.fields) {
    common::FieldType type;
    try {
      type = common::fieldTypeFromCode(f.datatype);
    } catch (const common::FormatError& e) {
      throw common::FormatError(what + ": field '" + f.name + "': " + e.what());
    }
    layout.fields.push_back(common::PointField{f.name, f.offset, type, f.count});
  }
  common::PointCloud cloud = common::decodePoints(layout, msg.data.data(), msg.data.size(),
                                                  msg.width, msg.height, msg.row_step, what);
  cloud.stamp = msg.header.stamp.toSec();
  cloud.frame_id = msg.header.frame_id;
  return cloud;
}

void toMsg(const common::PointCloud& cloud, sensor_msgs::PointCloud2* msg) {
  const common::PointLayout layout = common::layoutFor(cloud);
  msg->data = common::encodePoints(cloud, layout);
  msg->header.stamp.fromSec(cloud.stamp);
  msg->header.frame_id = cloud.frame_id;
  msg->height = cloud.height;
  msg->width = cloud.width;
  msg->is_bigendian = false;
  msg->point_step = layout.point_step;
  msg->row_step = layout.point_step * cloud.width;
  msg->is_dense = cloud.countValid() == cloud.size();
  msg->fields.clear();
  for (const common::PointField& f : layout.fields) {
    sensor_msgs::PointField field;
    field.name = f.name;
    field.offset = f.offset;
    field.datatype = static_cast<uint8_t>(f.type);
    field.count = f.count;
    msg->fields.push_back(field);
  }
}

sensor_msgs::PointCloud2 toMsg(const common::PointCloud& cloud) {
  sensor_msgs::PointCloud2 msg;
  toMsg(cloud, &msg);
  return msg;
}

}  // namespace conversions
}  // namespace hull_modelling
