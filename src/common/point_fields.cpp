#include "hull_modelling/common/point_fields.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace common {

size_t fieldTypeSize(FieldType type) {
  switch (type) {
    case FieldType::kInt8:
    case FieldType::kUint8:
      return 1;
    case FieldType::kInt16:
    case FieldType::kUint16:
      return 2;
    case FieldType::kInt32:
    case FieldType::kUint32:
    case FieldType::kFloat32:
      return 4;
    case FieldType::kFloat64:
      return 8;
  }
  return 0;
}

bool isFloatType(FieldType type) {
  return type == FieldType::kFloat32 || type == FieldType::kFloat64;
}

FieldType fieldTypeFromCode(int code) {
  if (code < 1 || code > 8) {
    throw FormatError("unknown point field datatype " + std::to_string(code));
  }
  return static_cast<FieldType>(code);
}

const PointField* PointLayout::find(const std::string& name) const {
  for (const PointField& f : fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

PointLayout ousterLayout() {
  PointLayout layout;
  layout.point_step = 48;
  layout.fields = {{"x", 0, FieldType::kFloat32, 1},    {"y", 4, FieldType::kFloat32, 1},
                   {"z", 8, FieldType::kFloat32, 1},    {"intensity", 16, FieldType::kFloat32, 1},
                   {"t", 20, FieldType::kUint32, 1},    {"reflectivity", 24, FieldType::kUint16, 1},
                   {"ring", 26, FieldType::kUint16, 1}, {"ambient", 28, FieldType::kUint16, 1},
                   {"range", 32, FieldType::kUint32, 1}};
  return layout;
}

namespace {

template <typename T>
T loadRaw(const uint8_t* p, bool swap) {
  uint8_t bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T v;
  std::memcpy(&v, bytes, sizeof(T));
  return v;
}

double loadAsDouble(const uint8_t* p, FieldType type, bool swap) {
  switch (type) {
    case FieldType::kInt8:
      return loadRaw<int8_t>(p, swap);
    case FieldType::kUint8:
      return loadRaw<uint8_t>(p, swap);
    case FieldType::kInt16:
      return loadRaw<int16_t>(p, swap);
    case FieldType::kUint16:
      return loadRaw<uint16_t>(p, swap);
    case FieldType::kInt32:
      return loadRaw<int32_t>(p, swap);
    case FieldType::kUint32:
      return loadRaw<uint32_t>(p, swap);
    case FieldType::kFloat32:
      return loadRaw<float>(p, swap);
    case FieldType::kFloat64:
      return loadRaw<double>(p, swap);
  }
  return 0.0;
}

// Packed colour: a float32 or uint32 whose bytes are 0x00RRGGBB.
Rgb loadPackedRgb(const uint8_t* p, FieldType type, bool swap) {
  uint32_t v = 0;
  if (type == FieldType::kFloat32 || type == FieldType::kUint32 || type == FieldType::kInt32) {
    v = loadRaw<uint32_t>(p, swap);
  } else {
    v = static_cast<uint32_t>(loadAsDouble(p, type, swap));
  }
  return Rgb{static_cast<uint8_t>((v >> 16) & 0xff), static_cast<uint8_t>((v >> 8) & 0xff),
             static_cast<uint8_t>(v & 0xff)};
}

template <typename T>
T clampTo(double v) {
  if (!std::isfinite(v)) return 0;
  v = std::round(v);
  v = std::min<double>(std::max<double>(v, std::numeric_limits<T>::lowest()),
                       std::numeric_limits<T>::max());
  return static_cast<T>(v);
}

enum class Target {
  kX,
  kY,
  kZ,
  kNx,
  kNy,
  kNz,
  kRgb,
  kRed,
  kGreen,
  kBlue,
  kIntensity,
  kTime,
  kReflectivity,
  kRing,
  kAmbient,
  kRange,
  kScalar,
  kSkip
};

struct Binding {
  const PointField* field;
  Target target;
  double scale = 1.0;  // for time (to seconds) and range (to mm)
  size_t scalar_index = 0;
};

}  // namespace

PointCloud decodePoints(const PointLayout& layout, const uint8_t* data, size_t data_size,
                        uint32_t width, uint32_t height, size_t row_step, const std::string& what,
                        bool mark_invalid) {
  const size_t step = layout.point_step;
  for (const PointField& f : layout.fields) {
    const size_t size = fieldTypeSize(f.type);
    if (size == 0) throw FormatError(what + ": field '" + f.name + "' has an unknown type");
    if (f.count == 0) continue;
    if (static_cast<size_t>(f.offset) + size * f.count > step) {
      throw FormatError(what + ": field '" + f.name + "' (offset " + std::to_string(f.offset) +
                        ", " + std::to_string(size * f.count) +
                        " bytes) lies outside the point step of " + std::to_string(step) +
                        " bytes");
    }
  }
  for (const char* axis : {"x", "y", "z"}) {
    const PointField* f = layout.find(axis);
    if (f == nullptr || f->count == 0) {
      throw FormatError(what + ": has no '" + axis + "' field");
    }
  }
  const size_t n = static_cast<size_t>(width) * height;
  if (n > 0) {
    if (step == 0) throw FormatError(what + ": point step is 0");
    if (row_step < static_cast<size_t>(width) * step) {
      throw FormatError(what + ": row step " + std::to_string(row_step) + " is smaller than " +
                        std::to_string(width) + " points of " + std::to_string(step) + " bytes");
    }
    const size_t row_bytes = static_cast<size_t>(width) * step;
    const bool overflow =
        height > 1 && height - 1 > (std::numeric_limits<size_t>::max() - row_bytes) / row_step;
    if (overflow || (height - 1) * row_step + row_bytes > data_size) {
      throw FormatError(what + ": holds " + std::to_string(data_size) + " bytes, fewer than " +
                        std::to_string(width) + " x " + std::to_string(height) + " points need");
    }
  }

  const bool swap = layout.big_endian;
  PointCloud cloud;
  cloud.width = width;
  cloud.height = height;
  cloud.points.resize(n);

  std::vector<Binding> bindings;
  auto bind = [&](const PointField& f, Target t, double scale = 1.0) {
    bindings.push_back(Binding{&f, t, scale, 0});
  };
  const bool has_normals =
      (layout.find("normal_x") && layout.find("normal_y") && layout.find("normal_z")) ||
      (layout.find("nx") && layout.find("ny") && layout.find("nz"));
  const bool has_rgb_channels = layout.find("r") && layout.find("g") && layout.find("b");
  const bool has_rgb_names = layout.find("red") && layout.find("green") && layout.find("blue");
  for (const PointField& f : layout.fields) {
    if (f.count == 0) continue;
    const std::string& name = f.name;
    const bool integer = !isFloatType(f.type);
    if (name == "x") {
      bind(f, Target::kX);
    } else if (name == "y") {
      bind(f, Target::kY);
    } else if (name == "z") {
      bind(f, Target::kZ);
    } else if (has_normals && (name == "normal_x" || name == "nx")) {
      bind(f, Target::kNx);
    } else if (has_normals && (name == "normal_y" || name == "ny")) {
      bind(f, Target::kNy);
    } else if (has_normals && (name == "normal_z" || name == "nz")) {
      bind(f, Target::kNz);
    } else if (name == "rgb" || name == "rgba") {
      bind(f, Target::kRgb);
    } else if ((has_rgb_channels && name == "r") || (has_rgb_names && name == "red")) {
      bind(f, Target::kRed);
    } else if ((has_rgb_channels && name == "g") || (has_rgb_names && name == "green")) {
      bind(f, Target::kGreen);
    } else if ((has_rgb_channels && name == "b") || (has_rgb_names && name == "blue")) {
      bind(f, Target::kBlue);
    } else if (name == "intensity") {
      bind(f, Target::kIntensity);
    } else if (name == "t" || name == "time") {
      // Integer times are nanoseconds (ouster-ros), float times seconds.
      bind(f, Target::kTime, integer ? 1e-9 : 1.0);
    } else if (name == "reflectivity") {
      bind(f, Target::kReflectivity);
    } else if (name == "ring") {
      bind(f, Target::kRing);
    } else if (name == "ambient") {
      bind(f, Target::kAmbient);
    } else if (name == "range") {
      // Integer ranges are millimetres (ouster-ros), float ranges metres.
      bind(f, Target::kRange, integer ? 1.0 : 1000.0);
    } else if (f.count == 1 && !name.empty() && name[0] != '_') {
      Binding b{&f, Target::kScalar, 1.0, cloud.scalars.size()};
      cloud.scalars.push_back(ScalarField{name, std::vector<float>(n)});
      bindings.push_back(b);
    }
  }
  for (const Binding& b : bindings) {
    switch (b.target) {
      case Target::kNx:
        cloud.normals.assign(n, Eigen::Vector3f::Zero());
        break;
      case Target::kRgb:
      case Target::kRed:
        cloud.colors.assign(n, Rgb{});
        break;
      case Target::kIntensity:
        cloud.intensity.assign(n, 0.f);
        break;
      case Target::kTime:
        cloud.time.assign(n, 0.0);
        break;
      case Target::kReflectivity:
        cloud.reflectivity.assign(n, 0);
        break;
      case Target::kRing:
        cloud.ring.assign(n, 0);
        break;
      case Target::kAmbient:
        cloud.ambient.assign(n, 0);
        break;
      case Target::kRange:
        cloud.range_mm.assign(n, 0);
        break;
      default:
        break;
    }
  }

  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (uint32_t row = 0; row < height; ++row) {
    const uint8_t* row_data = data + row * row_step;
    for (uint32_t col = 0; col < width; ++col) {
      const size_t i = static_cast<size_t>(row) * width + col;
      const uint8_t* p = row_data + static_cast<size_t>(col) * step;
      Eigen::Vector3f& point = cloud.points[i];
      for (const Binding& b : bindings) {
        const uint8_t* q = p + b.field->offset;
        const FieldType type = b.field->type;
        switch (b.target) {
          case Target::kX:
            point.x() = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kY:
            point.y() = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kZ:
            point.z() = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kNx:
            cloud.normals[i].x() = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kNy:
            cloud.normals[i].y() = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kNz:
            cloud.normals[i].z() = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kRgb:
            cloud.colors[i] = loadPackedRgb(q, type, swap);
            break;
          case Target::kRed:
            cloud.colors[i].r = clampTo<uint8_t>(loadAsDouble(q, type, swap));
            break;
          case Target::kGreen:
            cloud.colors[i].g = clampTo<uint8_t>(loadAsDouble(q, type, swap));
            break;
          case Target::kBlue:
            cloud.colors[i].b = clampTo<uint8_t>(loadAsDouble(q, type, swap));
            break;
          case Target::kIntensity:
            cloud.intensity[i] = static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kTime:
            cloud.time[i] = loadAsDouble(q, type, swap) * b.scale;
            break;
          case Target::kReflectivity:
            cloud.reflectivity[i] = clampTo<uint16_t>(loadAsDouble(q, type, swap));
            break;
          case Target::kRing:
            cloud.ring[i] = clampTo<uint16_t>(loadAsDouble(q, type, swap));
            break;
          case Target::kAmbient:
            cloud.ambient[i] = clampTo<uint16_t>(loadAsDouble(q, type, swap));
            break;
          case Target::kRange:
            cloud.range_mm[i] = clampTo<uint32_t>(loadAsDouble(q, type, swap) * b.scale);
            break;
          case Target::kScalar:
            cloud.scalars[b.scalar_index].values[i] =
                static_cast<float>(loadAsDouble(q, type, swap));
            break;
          case Target::kSkip:
            break;
        }
      }
      if (mark_invalid && !cloud.isValid(i)) point.setConstant(nan);
    }
  }
  return cloud;
}

double loadValue(const uint8_t* p, FieldType type, bool swap) {
  return loadAsDouble(p, type, swap);
}

PointLayout layoutFor(const PointCloud& cloud) {
  const bool lidar = !cloud.time.empty() || !cloud.ring.empty() || !cloud.reflectivity.empty() ||
                     !cloud.ambient.empty() || !cloud.range_mm.empty();
  PointLayout layout;
  uint32_t offset = 0;
  auto add = [&](const std::string& name, FieldType type) {
    layout.fields.push_back(PointField{name, offset, type, 1});
    offset += static_cast<uint32_t>(fieldTypeSize(type));
  };
  if (lidar) {
    layout = ousterLayout();
    offset = layout.point_step;
  } else {
    add("x", FieldType::kFloat32);
    add("y", FieldType::kFloat32);
    add("z", FieldType::kFloat32);
    if (!cloud.intensity.empty()) add("intensity", FieldType::kFloat32);
  }
  if (!cloud.normals.empty()) {
    add("normal_x", FieldType::kFloat32);
    add("normal_y", FieldType::kFloat32);
    add("normal_z", FieldType::kFloat32);
  }
  if (!cloud.colors.empty()) add("rgb", FieldType::kFloat32);
  for (const ScalarField& s : cloud.scalars) {
    if (!layout.find(s.name)) add(s.name, FieldType::kFloat32);
  }
  layout.point_step = offset;
  return layout;
}

namespace {

template <typename T>
void storeRaw(uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

void storeAs(uint8_t* p, FieldType type, double v) {
  switch (type) {
    case FieldType::kInt8:
      storeRaw(p, clampTo<int8_t>(v));
      break;
    case FieldType::kUint8:
      storeRaw(p, clampTo<uint8_t>(v));
      break;
    case FieldType::kInt16:
      storeRaw(p, clampTo<int16_t>(v));
      break;
    case FieldType::kUint16:
      storeRaw(p, clampTo<uint16_t>(v));
      break;
    case FieldType::kInt32:
      storeRaw(p, clampTo<int32_t>(v));
      break;
    case FieldType::kUint32:
      storeRaw(p, clampTo<uint32_t>(v));
      break;
    case FieldType::kFloat32:
      storeRaw(p, static_cast<float>(v));
      break;
    case FieldType::kFloat64:
      storeRaw(p, v);
      break;
  }
}

}  // namespace

void storeValue(uint8_t* p, FieldType type, double v) { storeAs(p, type, v); }

std::vector<uint8_t> encodePoints(const PointCloud& cloud, const PointLayout& layout) {
  cloud.validate();
  if (layout.big_endian) throw FormatError("encoding big-endian points is not supported");
  const size_t n = cloud.size();
  const size_t step = layout.point_step;
  std::vector<uint8_t> data(n * step, 0);
  const bool ouster_padding = layout.find("t") && layout.find("t")->offset == 20 && step >= 16;
  for (size_t i = 0; i < n; ++i) {
    uint8_t* p = data.data() + i * step;
    if (ouster_padding) storeRaw(p + 12, 1.0f);  // PCL's PointXYZ data[3]
    for (const PointField& f : layout.fields) {
      uint8_t* q = p + f.offset;
      const std::string& name = f.name;
      if (name == "x" || name == "y" || name == "z") {
        storeAs(q, f.type, cloud.points[i][name[0] - 'x']);
      } else if (name == "intensity") {
        storeAs(q, f.type, cloud.intensity.empty() ? 0.0 : cloud.intensity[i]);
      } else if (name == "t" || name == "time") {
        const double t = cloud.time.empty() ? 0.0 : cloud.time[i];
        storeAs(q, f.type, isFloatType(f.type) ? t : t * 1e9);
      } else if (name == "reflectivity") {
        storeAs(q, f.type, cloud.reflectivity.empty() ? 0 : cloud.reflectivity[i]);
      } else if (name == "ring") {
        storeAs(q, f.type, cloud.ring.empty() ? 0 : cloud.ring[i]);
      } else if (name == "ambient") {
        storeAs(q, f.type, cloud.ambient.empty() ? 0 : cloud.ambient[i]);
      } else if (name == "range") {
        const double mm = cloud.range_mm.empty() ? 0.0 : cloud.range_mm[i];
        storeAs(q, f.type, isFloatType(f.type) ? mm * 1e-3 : mm);
      } else if (name == "normal_x" || name == "normal_y" || name == "normal_z") {
        storeAs(q, f.type, cloud.normals.empty() ? 0.0 : cloud.normals[i][name[7] - 'x']);
      } else if (name == "rgb" || name == "rgba") {
        const Rgb c = cloud.colors.empty() ? Rgb{} : cloud.colors[i];
        const uint32_t packed = (uint32_t{c.r} << 16) | (uint32_t{c.g} << 8) | c.b;
        storeRaw(q, packed);
      } else if (const ScalarField* s = cloud.scalar(name)) {
        storeAs(q, f.type, s->values[i]);
      }
    }
  }
  return data;
}

}  // namespace common
}  // namespace hull_modelling
