#include "hull_modelling/common/pcd_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/common/point_fields.h"

namespace hull_modelling {
namespace common {

std::vector<uint8_t> lzfDecompress(const uint8_t* in, size_t in_size, size_t out_size) {
  std::vector<uint8_t> out(out_size);
  size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const size_t len = ctrl + 1;
      if (in_size - ip < len) throw FormatError("LZF block: literal run past the input");
      if (out_size - op < len) throw FormatError("LZF block: output larger than declared");
      std::memcpy(&out[op], &in[ip], len);
      ip += len;
      op += len;
      continue;
    }
    size_t len = ctrl >> 5;
    size_t back = (ctrl & 0x1f) << 8;
    if (len == 7) {
      if (ip >= in_size) throw FormatError("LZF block: truncated back reference");
      len += in[ip++];
    }
    if (ip >= in_size) throw FormatError("LZF block: truncated back reference");
    back += in[ip++];
    len += 2;
    if (back + 1 > op) throw FormatError("LZF block: back reference before the output start");
    if (out_size - op < len) throw FormatError("LZF block: output larger than declared");
    size_t ref = op - back - 1;
    for (size_t k = 0; k < len; ++k) out[op++] = out[ref++];  // may overlap
  }
  if (op != out_size) {
    throw FormatError("LZF block: decompressed " + std::to_string(op) + " bytes, expected " +
                      std::to_string(out_size));
  }
  return out;
}

namespace {

FieldType pcdType(char type, int size, const std::string& where) {
  if (type == 'F' && size == 4) return FieldType::kFloat32;
  if (type == 'F' && size == 8) return FieldType::kFloat64;
  if (type == 'U' && size == 1) return FieldType::kUint8;
  if (type == 'U' && size == 2) return FieldType::kUint16;
  if (type == 'U' && size == 4) return FieldType::kUint32;
  if (type == 'I' && size == 1) return FieldType::kInt8;
  if (type == 'I' && size == 2) return FieldType::kInt16;
  if (type == 'I' && size == 4) return FieldType::kInt32;
  // 64-bit integers have no PointField type; read them as doubles would lose
  // nothing the core uses, but they cannot be decoded bit-exactly, so refuse.
  throw FormatError(where + "unsupported field type " + std::string(1, type) +
                    std::to_string(size));
}

}  // namespace

PointCloud readPcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open: " + std::strerror(errno));
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  size_t pos = 0;
  std::vector<std::string> names;
  std::vector<int> sizes, counts;
  std::string types;
  long long width = -1, height = 1, points = -1;
  std::string data_kind;
  int line_number = 0;
  while (pos < bytes.size() && data_kind.empty()) {
    size_t end = pos;
    while (end < bytes.size() && bytes[end] != '\n') ++end;
    std::string line(reinterpret_cast<const char*>(bytes.data()) + pos, end - pos);
    pos = std::min(end + 1, bytes.size());
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(line_number) + ": ";
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS" || key == "COLUMNS") {
      std::string n;
      while (ss >> n) names.push_back(n);
    } else if (key == "SIZE" || key == "COUNT") {
      std::vector<int>& v = key == "SIZE" ? sizes : counts;
      std::string tok;
      while (ss >> tok) {
        char* stop = nullptr;
        const long x = std::strtol(tok.c_str(), &stop, 10);
        if (*stop != '\0' || x <= 0 || x > 1 << 20)
          throw FormatError(where + "bad " + key + " '" + tok + "'");
        v.push_back(static_cast<int>(x));
      }
    } else if (key == "TYPE") {
      std::string t;
      while (ss >> t) {
        if (t.size() != 1 || (t[0] != 'F' && t[0] != 'U' && t[0] != 'I')) {
          throw FormatError(where + "bad TYPE '" + t + "'");
        }
        types += t[0];
      }
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      long long x = -1;
      if (!(ss >> x) || x < 0 || x > 0xffffffffll) throw FormatError(where + "bad " + key);
      (key == "WIDTH" ? width : key == "HEIGHT" ? height : points) = x;
    } else if (key == "DATA") {
      ss >> data_kind;
      if (data_kind.empty()) throw FormatError(where + "DATA without a kind");
    } else {
      throw FormatError(where + "unexpected header line '" + line + "'");
    }
  }
  if (data_kind.empty()) throw FormatError(path + ": not a PCD file (no DATA line)");
  if (names.empty()) throw FormatError(path + ": header has no FIELDS");
  if (counts.empty()) counts.assign(names.size(), 1);
  if (sizes.size() != names.size() || types.size() != names.size() ||
      counts.size() != names.size()) {
    throw FormatError(path + ": FIELDS, SIZE, TYPE and COUNT have different lengths");
  }
  if (width < 0) width = points;
  if (points < 0) points = width * height;
  if (width < 0 || width * height != points) {
    throw FormatError(path + ": WIDTH x HEIGHT (" + std::to_string(width) + " x " +
                      std::to_string(height) + ") does not equal POINTS " + std::to_string(points));
  }

  PointLayout layout;
  uint32_t offset = 0;
  for (size_t k = 0; k < names.size(); ++k) {
    const FieldType type = pcdType(types[k], sizes[k], path + ": field '" + names[k] + "': ");
    layout.fields.push_back(PointField{names[k], offset, type, static_cast<uint32_t>(counts[k])});
    offset += static_cast<uint32_t>(sizes[k] * counts[k]);
  }
  layout.point_step = offset;
  const size_t n = static_cast<size_t>(points);
  const size_t step = layout.point_step;
  const size_t total = n * step;

  std::vector<uint8_t> records;
  const uint8_t* data = nullptr;
  if (data_kind == "ascii") {
    size_t values = 0;
    for (const PointField& f : layout.fields) values += f.count;
    // Each value takes at least one character and one separator.
    if ((bytes.size() - pos + 1) / 2 < n * values) {
      throw FormatError(path + ": file is too short for " + std::to_string(n) + " ascii points");
    }
    records.resize(total);
    const char* text = reinterpret_cast<const char*>(bytes.data());
    size_t p = pos;
    for (size_t i = 0; i < n; ++i) {
      for (const PointField& f : layout.fields) {
        for (uint32_t c = 0; c < f.count; ++c) {
          while (p < bytes.size() && std::isspace(static_cast<unsigned char>(text[p]))) ++p;
          size_t e = p;
          while (e < bytes.size() && !std::isspace(static_cast<unsigned char>(text[e]))) ++e;
          if (e == p) {
            throw FormatError(path + ": file ends at point " + std::to_string(i) + " of " +
                              std::to_string(n));
          }
          const std::string token(text + p, e - p);
          p = e;
          char* stop = nullptr;
          const double v = std::strtod(token.c_str(), &stop);
          if (*stop != '\0') {
            throw FormatError(path + ": '" + token + "' is not a number (point " +
                              std::to_string(i) + ", field " + f.name + ")");
          }
          storeValue(&records[i * step + f.offset + c * fieldTypeSize(f.type)], f.type, v);
        }
      }
    }
    data = records.data();
  } else if (data_kind == "binary") {
    if (bytes.size() - pos < total) {
      throw FormatError(path + ": binary data is truncated: " + std::to_string(bytes.size() - pos) +
                        " bytes for " + std::to_string(n) + " points of " + std::to_string(step) +
                        " bytes");
    }
    data = bytes.data() + pos;
  } else if (data_kind == "binary_compressed") {
    if (bytes.size() - pos < 8) throw FormatError(path + ": compressed data header is truncated");
    uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, &bytes[pos], 4);
    std::memcpy(&uncompressed, &bytes[pos + 4], 4);
    if (uncompressed != total) {
      throw FormatError(path + ": compressed data holds " + std::to_string(uncompressed) +
                        " bytes, expected " + std::to_string(total));
    }
    if (bytes.size() - pos - 8 < compressed)
      throw FormatError(path + ": compressed data is truncated");
    // LZF expands at most about 132 times (a 264-byte copy from 2 bytes).
    if (uncompressed / 132 > compressed + 1) {
      throw FormatError(path + ": compressed data is too short for " + std::to_string(n) +
                        " points");
    }
    std::vector<uint8_t> soa;
    try {
      soa = lzfDecompress(&bytes[pos + 8], compressed, uncompressed);
    } catch (const FormatError& e) {
      throw FormatError(path + ": " + e.what());
    }
    // Field-major (each field for all points) to point-major records.
    records.resize(total);
    size_t src = 0;
    for (const PointField& f : layout.fields) {
      const size_t fs = fieldTypeSize(f.type) * f.count;
      for (size_t i = 0; i < n; ++i, src += fs)
        std::memcpy(&records[i * step + f.offset], &soa[src], fs);
    }
    data = records.data();
  } else {
    throw FormatError(path + ": unknown DATA kind '" + data_kind + "'");
  }
  return decodePoints(layout, data, total, static_cast<uint32_t>(width),
                      static_cast<uint32_t>(height), static_cast<size_t>(width) * step, path);
}

void writePcd(const std::string& path, const PointCloud& cloud) {
  const PointLayout layout = layoutFor(cloud);
  const std::vector<uint8_t> data = encodePoints(cloud, layout);
  std::vector<PointField> fields = layout.fields;
  std::sort(fields.begin(), fields.end(),
            [](const PointField& a, const PointField& b) { return a.offset < b.offset; });
  std::ostringstream names, sizes, types, counts;
  uint32_t offset = 0;
  auto add = [&](const std::string& name, size_t size, char type, uint32_t count) {
    names << ' ' << name;
    sizes << ' ' << size;
    types << ' ' << type;
    counts << ' ' << count;
  };
  for (const PointField& f : fields) {
    if (f.offset > offset) add("_", 1, 'U', f.offset - offset);  // padding bytes
    const char type =
        isFloatType(f.type) ? 'F'
        : (f.type == FieldType::kInt8 || f.type == FieldType::kInt16 || f.type == FieldType::kInt32)
            ? 'I'
            : 'U';
    add(f.name, fieldTypeSize(f.type), type, f.count);
    offset = f.offset + static_cast<uint32_t>(fieldTypeSize(f.type) * f.count);
  }
  if (layout.point_step > offset) add("_", 1, 'U', layout.point_step - offset);
  std::ostringstream header;
  header << "# .PCD v0.7 - Point Cloud Data file format\n"
         << "VERSION 0.7\n"
         << "FIELDS" << names.str() << "\nSIZE" << sizes.str() << "\nTYPE" << types.str()
         << "\nCOUNT" << counts.str() << "\nWIDTH " << cloud.width << "\nHEIGHT " << cloud.height
         << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << cloud.size() << "\nDATA binary\n";
  const std::string text = header.str();
  writeFileAtomically(path, [&](std::ostream& out) {
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.write(reinterpret_cast<const char*>(data.data()),
              static_cast<std::streamsize>(data.size()));
  });
}

}  // namespace common
}  // namespace hull_modelling
