#include "hull_modelling/tsdf/io.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <ostream>
#include <string>
#include <vector>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace tsdf {

namespace {

constexpr char kMagic[8] = {'H', 'M', 'T', 'S', 'D', 'F', '\0', '\1'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderBytes = 8 + 4 + 4 + 4 + 8;
constexpr size_t kVoxelBytes = 15;
constexpr uint32_t kMaxVoxelsPerSide = 256;

// Little-endian encoding, whatever the host.
void putU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void putU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void putF32(std::string* out, float f) {
  uint32_t v;
  std::memcpy(&v, &f, sizeof v);
  putU32(out, v);
}

// Reads from a byte buffer; never past its end.
class Reader {
 public:
  Reader(const std::string& data, const std::string& path) : data_(data), path_(path) {}

  size_t remaining() const { return data_.size() - pos_; }

  void need(size_t n, const char* what) const {
    if (remaining() < n) {
      fail(std::string("truncated file: ") + what + " needs " + std::to_string(n) +
           " bytes at offset " + std::to_string(pos_) + ", " + std::to_string(remaining()) +
           " left");
    }
  }
  uint32_t u32(const char* what) {
    need(4, what);
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(byte(pos_ + i)) << (8 * i);
    pos_ += 4;
    return v;
  }
  uint64_t u64(const char* what) {
    need(8, what);
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(byte(pos_ + i)) << (8 * i);
    pos_ += 8;
    return v;
  }
  int32_t i32(const char* what) { return static_cast<int32_t>(u32(what)); }
  float f32(const char* what) {
    const uint32_t v = u32(what);
    float f;
    std::memcpy(&f, &v, sizeof f);
    return f;
  }
  uint8_t u8(const char* what) {
    need(1, what);
    return byte(pos_++);
  }
  std::string bytes(size_t n, const char* what) {
    need(n, what);
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }

  [[noreturn]] void fail(const std::string& reason) const {
    throw common::FormatError("TSDF map " + path_ + ": " + reason);
  }

 private:
  uint8_t byte(size_t i) const { return static_cast<uint8_t>(data_[i]); }

  const std::string& data_;
  const std::string& path_;
  size_t pos_ = 0;
};

bool indexLess(const Index3& a, const Index3& b) {
  if (a.x() != b.x()) return a.x() < b.x();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.z() < b.z();
}

}  // namespace

void saveLayer(const std::string& path, const TsdfLayer& layer) {
  std::vector<Index3> indices = layer.blockIndices();
  std::sort(indices.begin(), indices.end(), indexLess);
  const size_t n = static_cast<size_t>(layer.voxelsPerSide());
  const size_t voxels = n * n * n;
  std::string data;
  data.reserve(kHeaderBytes + indices.size() * (12 + voxels * kVoxelBytes));
  data.append(kMagic, sizeof kMagic);
  putU32(&data, kVersion);
  putF32(&data, layer.voxelSize());
  putU32(&data, static_cast<uint32_t>(n));
  putU64(&data, indices.size());
  for (const Index3& index : indices) {
    for (int k = 0; k < 3; ++k) putU32(&data, static_cast<uint32_t>(index[k]));
    for (const TsdfVoxel& v : layer.block(index)->voxels()) {
      putF32(&data, v.distance);
      putF32(&data, v.weight);
      putF32(&data, v.intensity);
      data.push_back(static_cast<char>(v.r));
      data.push_back(static_cast<char>(v.g));
      data.push_back(static_cast<char>(v.b));
    }
  }
  common::writeFileAtomically(path, [&data](std::ostream& out) {
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
  });
}

TsdfLayer loadLayer(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw common::IoError("cannot open the TSDF map " + path);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw common::IoError("cannot read the TSDF map " + path);

  Reader r(data, path);
  if (r.remaining() < sizeof kMagic || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0) {
    r.fail("not a hull_modelling TSDF map (wrong magic)");
  }
  r.bytes(sizeof kMagic, "the magic");
  const uint32_t version = r.u32("the version");
  if (version != kVersion) {
    r.fail("unsupported version " + std::to_string(version) + " (this build reads " +
           std::to_string(kVersion) + ")");
  }
  const float voxel_size = r.f32("the voxel size");
  if (!std::isfinite(voxel_size) || !(voxel_size > 0.0f)) {
    r.fail("the voxel size " + std::to_string(voxel_size) + " is not a positive number");
  }
  const uint32_t n = r.u32("the block size");
  if (n < 2 || n > kMaxVoxelsPerSide) {
    r.fail("a block of " + std::to_string(n) + " voxels per side is out of range [2, " +
           std::to_string(kMaxVoxelsPerSide) + "]");
  }
  const uint64_t count = r.u64("the block count");
  const uint64_t voxels = static_cast<uint64_t>(n) * n * n;
  const uint64_t block_bytes = 12 + voxels * kVoxelBytes;
  // Checked before anything is allocated: a huge count in a short file fails here.
  if (count > r.remaining() / block_bytes) {
    r.fail("truncated file: " + std::to_string(count) + " blocks need " +
           std::to_string(block_bytes) + " bytes each, " + std::to_string(r.remaining()) +
           " bytes left");
  }
  if (r.remaining() != count * block_bytes) {
    r.fail(std::to_string(r.remaining() - count * block_bytes) +
           " unexpected bytes after the last block");
  }

  TsdfLayer layer(voxel_size, static_cast<int>(n));
  for (uint64_t b = 0; b < count; ++b) {
    Index3 index;
    for (int k = 0; k < 3; ++k) index[k] = r.i32("a block index");
    if (layer.block(index) != nullptr) {
      r.fail("block (" + std::to_string(index.x()) + ", " + std::to_string(index.y()) + ", " +
             std::to_string(index.z()) + ") appears twice");
    }
    Block& block = layer.allocateBlock(index);
    for (TsdfVoxel& v : block.voxels()) {
      v.distance = r.f32("a voxel");
      v.weight = r.f32("a voxel");
      v.intensity = r.f32("a voxel");
      v.r = r.u8("a voxel");
      v.g = r.u8("a voxel");
      v.b = r.u8("a voxel");
      if (!std::isfinite(v.distance) || !std::isfinite(v.weight) || v.weight < 0.0f ||
          !std::isfinite(v.intensity)) {
        r.fail("block " + std::to_string(b) + " holds a non-finite or negative voxel value");
      }
    }
    block.markUpdated();
  }
  return layer;
}

}  // namespace tsdf
}  // namespace hull_modelling
