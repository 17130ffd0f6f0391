#include "hull_modelling/common/ply_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/point_fields.h"

namespace hull_modelling {
namespace common {

namespace {

enum class Encoding { kAscii, kBinaryLittle, kBinaryBig };

struct PlyProperty {
  std::string name;
  FieldType type = FieldType::kFloat32;
  bool is_list = false;
  FieldType count_type = FieldType::kUint8;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
  bool hasList() const {
    for (const PlyProperty& p : properties) {
      if (p.is_list) return true;
    }
    return false;
  }
};

bool parseType(const std::string& s, FieldType* type) {
  static const std::pair<const char*, FieldType> kTypes[] = {
      {"char", FieldType::kInt8},      {"int8", FieldType::kInt8},
      {"uchar", FieldType::kUint8},    {"uint8", FieldType::kUint8},
      {"short", FieldType::kInt16},    {"int16", FieldType::kInt16},
      {"ushort", FieldType::kUint16},  {"uint16", FieldType::kUint16},
      {"int", FieldType::kInt32},      {"int32", FieldType::kInt32},
      {"uint", FieldType::kUint32},    {"uint32", FieldType::kUint32},
      {"float", FieldType::kFloat32},  {"float32", FieldType::kFloat32},
      {"double", FieldType::kFloat64}, {"float64", FieldType::kFloat64}};
  for (const auto& t : kTypes) {
    if (s == t.first) {
      *type = t.second;
      return true;
    }
  }
  return false;
}

const char* typeName(FieldType type) {
  switch (type) {
    case FieldType::kInt8:
      return "char";
    case FieldType::kUint8:
      return "uchar";
    case FieldType::kInt16:
      return "short";
    case FieldType::kUint16:
      return "ushort";
    case FieldType::kInt32:
      return "int";
    case FieldType::kUint32:
      return "uint";
    case FieldType::kFloat32:
      return "float";
    case FieldType::kFloat64:
      return "double";
  }
  return "float";
}

std::vector<uint8_t> readWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) throw IoError(path + ": read failed");
  return bytes;
}

// Reads values one after another from the body, ASCII or binary, with bounds checks.
class BodyReader {
 public:
  BodyReader(const std::string& path, const std::vector<uint8_t>& bytes, size_t pos,
             Encoding encoding)
      : path_(path), bytes_(bytes), pos_(pos), encoding_(encoding) {}

  double next(FieldType type, const std::string& context) {
    if (encoding_ == Encoding::kAscii) {
      while (pos_ < bytes_.size() && std::isspace(bytes_[pos_])) ++pos_;
      if (pos_ >= bytes_.size()) {
        throw FormatError(path_ + ": file ends in " + context);
      }
      size_t end = pos_;
      while (end < bytes_.size() && !std::isspace(bytes_[end])) ++end;
      const std::string token(reinterpret_cast<const char*>(&bytes_[pos_]), end - pos_);
      pos_ = end;
      char* stop = nullptr;
      const double v = std::strtod(token.c_str(), &stop);
      if (stop == token.c_str() || *stop != '\0') {
        throw FormatError(path_ + ": '" + token + "' is not a number in " + context);
      }
      return v;
    }
    const size_t size = fieldTypeSize(type);
    if (bytes_.size() - pos_ < size) {
      throw FormatError(path_ + ": file is truncated in " + context);
    }
    const double v = loadValue(&bytes_[pos_], type, encoding_ == Encoding::kBinaryBig);
    pos_ += size;
    return v;
  }

  // A binary block of `size` bytes, or throws.
  const uint8_t* take(size_t size, const std::string& context) {
    if (bytes_.size() - pos_ < size) {
      throw FormatError(path_ + ": file is truncated in " + context + " (needs " +
                        std::to_string(size) + " bytes, " + std::to_string(bytes_.size() - pos_) +
                        " left)");
    }
    const uint8_t* p = &bytes_[pos_];
    pos_ += size;
    return p;
  }

 private:
  const std::string& path_;
  const std::vector<uint8_t>& bytes_;
  size_t pos_;
  Encoding encoding_;
};

PointLayout vertexLayout(const PlyElement& element) {
  PointLayout layout;
  uint32_t offset = 0;
  for (const PlyProperty& p : element.properties) {
    layout.fields.push_back(PointField{p.name, offset, p.type, 1});
    offset += static_cast<uint32_t>(fieldTypeSize(p.type));
  }
  layout.point_step = offset;
  return layout;
}

void readFaceRecord(const std::string& path, const PlyElement& element, size_t record,
                    BodyReader* reader, size_t num_vertices, std::vector<Eigen::Vector3i>* out) {
  std::vector<int> polygon;
  for (const PlyProperty& p : element.properties) {
    const std::string context = "element '" + element.name + "' record " + std::to_string(record);
    const bool indices = p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index");
    if (!p.is_list) {
      reader->next(p.type, context);
      continue;
    }
    const double count = reader->next(p.count_type, context);
    if (count < 0 || count > 1e6 || count != std::floor(count)) {
      throw FormatError(path + ": bad list length " + std::to_string(count) + " in " + context);
    }
    const size_t k = static_cast<size_t>(count);
    if (indices) polygon.resize(k);
    for (size_t j = 0; j < k; ++j) {
      const double v = reader->next(p.type, context);
      if (!indices) continue;
      if (v < 0 || v >= static_cast<double>(num_vertices) || v != std::floor(v)) {
        throw FormatError(path + ": face " + std::to_string(record) + " refers to vertex " +
                          std::to_string(static_cast<long long>(v)) + " of " +
                          std::to_string(num_vertices));
      }
      polygon[j] = static_cast<int>(v);
    }
  }
  for (size_t j = 2; j < polygon.size(); ++j) {
    out->emplace_back(polygon[0], polygon[j - 1], polygon[j]);
  }
}

}  // namespace

TriangleMesh readPly(const std::string& path) {
  const std::vector<uint8_t> bytes = readWholeFile(path);
  // Header: text lines up to "end_header".
  size_t pos = 0;
  auto nextLine = [&](std::string* line) {
    if (pos >= bytes.size()) return false;
    size_t end = pos;
    while (end < bytes.size() && bytes[end] != '\n') ++end;
    line->assign(reinterpret_cast<const char*>(bytes.data()) + pos, end - pos);
    if (!line->empty() && line->back() == '\r') line->pop_back();
    pos = std::min(end + 1, bytes.size());
    return true;
  };
  std::string line;
  if (!nextLine(&line) || line != "ply")
    throw FormatError(path + ": not a PLY file (no 'ply' magic)");
  Encoding encoding = Encoding::kAscii;
  bool have_format = false, have_end = false;
  std::vector<PlyElement> elements;
  int line_number = 1;
  while (nextLine(&line)) {
    ++line_number;
    std::istringstream ss(line);
    std::string keyword;
    ss >> keyword;
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      have_end = true;
      break;
    }
    if (keyword == "format") {
      std::string name, version;
      ss >> name >> version;
      if (name == "ascii") {
        encoding = Encoding::kAscii;
      } else if (name == "binary_little_endian") {
        encoding = Encoding::kBinaryLittle;
      } else if (name == "binary_big_endian") {
        encoding = Encoding::kBinaryBig;
      } else {
        throw FormatError(where + "unknown format '" + name + "'");
      }
      have_format = true;
    } else if (keyword == "element") {
      PlyElement e;
      long long count = -1;
      ss >> e.name >> count;
      if (e.name.empty() || !ss || count < 0)
        throw FormatError(where + "bad element line '" + line + "'");
      e.count = static_cast<size_t>(count);
      elements.push_back(e);
    } else if (keyword == "property") {
      if (elements.empty()) throw FormatError(where + "property before any element");
      PlyProperty p;
      std::string type;
      ss >> type;
      if (type == "list") {
        std::string count_type, item_type;
        ss >> count_type >> item_type >> p.name;
        p.is_list = true;
        if (!parseType(count_type, &p.count_type) || !parseType(item_type, &p.type) ||
            isFloatType(p.count_type)) {
          throw FormatError(where + "bad list property '" + line + "'");
        }
      } else {
        ss >> p.name;
        if (!parseType(type, &p.type))
          throw FormatError(where + "unknown property type '" + type + "'");
      }
      if (p.name.empty()) throw FormatError(where + "property without a name");
      elements.back().properties.push_back(p);
    } else {
      throw FormatError(where + "unexpected header line '" + line + "'");
    }
  }
  if (!have_end) throw FormatError(path + ": header has no end_header");
  if (!have_format) throw FormatError(path + ": header has no format line");

  TriangleMesh mesh;
  bool have_vertices = false;
  BodyReader reader(path, bytes, pos, encoding);
  for (const PlyElement& e : elements) {
    const std::string context = "element '" + e.name + "'";
    if (e.name == "vertex") {
      if (e.hasList()) throw FormatError(path + ": list properties on vertices are not supported");
      if (e.count > 0xffffffffull) throw FormatError(path + ": too many vertices");
      const PointLayout layout = vertexLayout(e);
      std::vector<uint8_t> ascii_buffer;
      const uint8_t* data = nullptr;
      const size_t size = e.count * layout.point_step;
      if (encoding == Encoding::kAscii) {
        ascii_buffer.resize(size);
        for (size_t i = 0; i < e.count; ++i) {
          uint8_t* record = ascii_buffer.data() + i * layout.point_step;
          for (const PointField& f : layout.fields) {
            storeValue(record + f.offset, f.type,
                       reader.next(f.type, "vertex " + std::to_string(i)));
          }
        }
        data = ascii_buffer.data();
      } else {
        data = reader.take(size, "the vertex data");
      }
      PointLayout decode_layout = layout;
      decode_layout.big_endian = encoding == Encoding::kBinaryBig;
      mesh.vertices = decodePoints(decode_layout, data, size, static_cast<uint32_t>(e.count), 1,
                                   size, path, /*mark_invalid=*/false);
      have_vertices = true;
    } else if (e.name == "face") {
      if (!have_vertices) throw FormatError(path + ": faces come before the vertices");
      mesh.triangles.reserve(e.count);
      for (size_t i = 0; i < e.count; ++i) {
        readFaceRecord(path, e, i, &reader, mesh.vertices.size(), &mesh.triangles);
      }
    } else {
      for (size_t i = 0; i < e.count; ++i) {
        for (const PlyProperty& p : e.properties) {
          const std::string rc = context + " record " + std::to_string(i);
          if (!p.is_list) {
            reader.next(p.type, rc);
            continue;
          }
          const double k = reader.next(p.count_type, rc);
          if (k < 0 || k > 1e6) throw FormatError(path + ": bad list length in " + rc);
          for (size_t j = 0; j < static_cast<size_t>(k); ++j) reader.next(p.type, rc);
        }
      }
    }
  }
  if (!have_vertices) throw FormatError(path + ": has no vertex element");
  return mesh;
}

namespace {

struct WriteProperty {
  std::string name;
  FieldType type;
  std::function<double(size_t)> value;
};

std::vector<WriteProperty> vertexProperties(const PointCloud& c) {
  std::vector<WriteProperty> props;
  for (int k = 0; k < 3; ++k) {
    props.push_back({std::string(1, char('x' + k)), FieldType::kFloat32,
                     [&c, k](size_t i) { return c.points[i][k]; }});
  }
  if (!c.normals.empty()) {
    for (int k = 0; k < 3; ++k) {
      props.push_back({std::string("n") + char('x' + k), FieldType::kFloat32,
                       [&c, k](size_t i) { return c.normals[i][k]; }});
    }
  }
  if (!c.colors.empty()) {
    props.push_back({"red", FieldType::kUint8, [&c](size_t i) { return c.colors[i].r; }});
    props.push_back({"green", FieldType::kUint8, [&c](size_t i) { return c.colors[i].g; }});
    props.push_back({"blue", FieldType::kUint8, [&c](size_t i) { return c.colors[i].b; }});
  }
  if (!c.intensity.empty()) {
    props.push_back({"intensity", FieldType::kFloat32, [&c](size_t i) { return c.intensity[i]; }});
  }
  if (!c.time.empty()) {
    props.push_back({"time", FieldType::kFloat64, [&c](size_t i) { return c.time[i]; }});
  }
  if (!c.reflectivity.empty()) {
    props.push_back(
        {"reflectivity", FieldType::kUint16, [&c](size_t i) { return c.reflectivity[i]; }});
  }
  if (!c.ring.empty()) {
    props.push_back({"ring", FieldType::kUint16, [&c](size_t i) { return c.ring[i]; }});
  }
  if (!c.ambient.empty()) {
    props.push_back({"ambient", FieldType::kUint16, [&c](size_t i) { return c.ambient[i]; }});
  }
  if (!c.range_mm.empty()) {
    props.push_back({"range", FieldType::kUint32, [&c](size_t i) { return c.range_mm[i]; }});
  }
  for (const ScalarField& s : c.scalars) {
    props.push_back({s.name, FieldType::kFloat32, [&s](size_t i) { return s.values[i]; }});
  }
  return props;
}

void writeAsciiValue(std::ostream& out, FieldType type, double v) {
  char buf[40];
  if (type == FieldType::kFloat32) {
    std::snprintf(buf, sizeof(buf), "%.9g", v);
  } else if (type == FieldType::kFloat64) {
    std::snprintf(buf, sizeof(buf), "%.17g", v);
  } else {
    std::snprintf(buf, sizeof(buf), "%lld", static_cast<long long>(std::llround(v)));
  }
  out << buf;
}

void writePlyImpl(const std::string& path, const PointCloud& v,
                  const std::vector<Eigen::Vector3i>& triangles, PlyFormat format) {
  for (const ScalarField& s : v.scalars) {
    if (s.name.empty() || s.name.find_first_of(" \t\r\n") != std::string::npos) {
      throw FormatError(path + ": scalar field name '" + s.name + "' is not a valid PLY name");
    }
  }
  const std::vector<WriteProperty> props = vertexProperties(v);
  const bool ascii = format == PlyFormat::kAscii;
  writeFileAtomically(path, [&](std::ostream& out) {
    out << "ply\nformat " << (ascii ? "ascii" : "binary_little_endian") << " 1.0\n";
    out << "comment written by hull_modelling\n";
    if (!v.frame_id.empty()) out << "comment frame_id " << v.frame_id << "\n";
    out << "element vertex " << v.size() << "\n";
    for (const WriteProperty& p : props)
      out << "property " << typeName(p.type) << " " << p.name << "\n";
    if (!triangles.empty()) {
      out << "element face " << triangles.size() << "\n";
      out << "property list uchar int vertex_indices\n";
    }
    out << "end_header\n";
    if (ascii) {
      for (size_t i = 0; i < v.size(); ++i) {
        for (size_t k = 0; k < props.size(); ++k) {
          if (k) out << ' ';
          writeAsciiValue(out, props[k].type, props[k].value(i));
        }
        out << '\n';
      }
      for (const Eigen::Vector3i& t : triangles) {
        out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
      }
      return;
    }
    size_t record = 0;
    for (const WriteProperty& p : props) record += fieldTypeSize(p.type);
    std::vector<uint8_t> buffer;
    const size_t chunk = 65536;
    buffer.resize(std::min(v.size(), chunk) * record);
    for (size_t start = 0; start < v.size(); start += chunk) {
      const size_t end = std::min(v.size(), start + chunk);
      uint8_t* p = buffer.data();
      for (size_t i = start; i < end; ++i) {
        for (const WriteProperty& prop : props) {
          storeValue(p, prop.type, prop.value(i));
          p += fieldTypeSize(prop.type);
        }
      }
      out.write(reinterpret_cast<const char*>(buffer.data()), (end - start) * record);
    }
    std::vector<uint8_t> faces(triangles.size() * 13);
    uint8_t* p = faces.data();
    for (const Eigen::Vector3i& t : triangles) {
      *p++ = 3;
      for (int k = 0; k < 3; ++k, p += 4) storeValue(p, FieldType::kInt32, t[k]);
    }
    out.write(reinterpret_cast<const char*>(faces.data()), faces.size());
  });
}

}  // namespace

void writePly(const std::string& path, const TriangleMesh& mesh, PlyFormat format) {
  mesh.validate();
  writePlyImpl(path, mesh.vertices, mesh.triangles, format);
}

void writePly(const std::string& path, const PointCloud& cloud, PlyFormat format) {
  cloud.validate();
  writePlyImpl(path, cloud, {}, format);
}

}  // namespace common
}  // namespace hull_modelling
