#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace hull_modelling {
namespace leica {

/// A whole file, read-only: memory-mapped when it is a regular file, otherwise
/// read into a buffer. Throws IoError naming the file.
class MappedFile {
 public:
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
  void* map_ = nullptr;
  std::vector<uint8_t> buffer_;
};

}  // namespace leica
}  // namespace hull_modelling
