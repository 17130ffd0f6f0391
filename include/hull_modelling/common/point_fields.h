#pragma once

// Packed point records described by named, typed fields: the layout shared by
// sensor_msgs/PointCloud2 and PCD files. One decoder and one encoder serve both.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hull_modelling/common/point_cloud.h"

namespace hull_modelling {
namespace common {

/// Numeric values equal sensor_msgs/PointField's datatype constants.
enum class FieldType : uint8_t {
  kInt8 = 1,
  kUint8 = 2,
  kInt16 = 3,
  kUint16 = 4,
  kInt32 = 5,
  kUint32 = 6,
  kFloat32 = 7,
  kFloat64 = 8,
};

size_t fieldTypeSize(FieldType type);
bool isFloatType(FieldType type);
/// Throws FormatError for a value that is not a FieldType.
FieldType fieldTypeFromCode(int code);

struct PointField {
  std::string name;
  uint32_t offset = 0;
  FieldType type = FieldType::kFloat32;
  uint32_t count = 1;
};

struct PointLayout {
  std::vector<PointField> fields;
  uint32_t point_step = 0;  ///< bytes per point
  bool big_endian = false;

  const PointField* find(const std::string& name) const;
};

/// The 48-byte point of ouster-ros (`ouster_ros::Point`): x y z at 0/4/8, intensity
/// at 16, t (uint32 ns) at 20, reflectivity 24, ring 26, ambient 28, range (uint32
/// mm) at 32.
PointLayout ousterLayout();

/// Decodes `height` rows of `width` points, row i starting at data + i * row_step.
/// Field names map to attributes: x y z; normal_x/y/z (or nx/ny/nz); rgb or rgba
/// (packed in a float32 or uint32) or r g b / red green blue; intensity; t or time
/// (integer: ns, float: s); reflectivity; ring; ambient; range (integer: mm,
/// float: m). Other single-valued fields become scalar fields. With
/// `mark_invalid`, points with a non-finite or all-zero xyz are set to NaN.
/// Throws FormatError when x, y or z is missing, a field lies outside the point,
/// or the buffer is too small. `what` prefixes the error messages.
PointCloud decodePoints(const PointLayout& layout, const uint8_t* data, size_t data_size,
                        uint32_t width, uint32_t height, size_t row_step,
                        const std::string& what = "point cloud", bool mark_invalid = true);

/// One value of that type at p, byte-swapped when `swap`.
double loadValue(const uint8_t* p, FieldType type, bool swap = false);
/// Stores v at p in that type, little endian, rounded and clamped for integers.
void storeValue(uint8_t* p, FieldType type, double v);

/// The layout encodePoints uses for this cloud: the ouster-ros point when the cloud
/// has any lidar attribute (time, ring, reflectivity, ambient, range), otherwise
/// x y z followed by whichever of intensity, normals, rgb and scalars it has.
PointLayout layoutFor(const PointCloud& cloud);

/// Packs every point (little endian) in layoutFor(cloud). Absent attributes are 0.
std::vector<uint8_t> encodePoints(const PointCloud& cloud, const PointLayout& layout);

}  // namespace common
}  // namespace hull_modelling
