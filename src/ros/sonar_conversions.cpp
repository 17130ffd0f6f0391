#include "hull_modelling/ros/sonar_conversions.h"

namespace hull_modelling {
namespace conversions {

sonar::Ping pingFromMsg(const hull_modelling::ProjectedSonarImage& msg) {
  sonar::Ping p;
  p.stamp = msg.header.stamp.toSec();
  p.frame_id = msg.header.frame_id;
  p.beam_directions.reserve(msg.beam_directions.size());
  for (const geometry_msgs::Vector3& d : msg.beam_directions) {
    p.beam_directions.emplace_back(static_cast<float>(d.x), static_cast<float>(d.y),
                                   static_cast<float>(d.z));
  }
  p.ranges = msg.ranges;
  p.beam_count = msg.image.beam_count;
  p.dtype = msg.image.dtype;
  p.is_bigendian = msg.image.is_bigendian;
  p.data = msg.image.data;
  return p;
}

}  // namespace conversions
}  // namespace hull_modelling
