#pragma once

// Little-endian byte strings built value by value, for hand-made SDB files.

#include <cstdint>
#include <cstring>
#include <string>

namespace hull_modelling {
namespace test {

class Bytes {
 public:
  Bytes& u8(uint8_t v) {
    s_.push_back(static_cast<char>(v));
    return *this;
  }
  Bytes& u16(uint16_t v) { return u8(v & 0xff).u8(v >> 8); }
  Bytes& u32(uint32_t v) { return u16(v & 0xffff).u16(v >> 16); }
  Bytes& f32(float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, 4);
    return u32(bits);
  }
  Bytes& zeros(size_t n) {
    s_.append(n, '\0');
    return *this;
  }
  /// One record: x y z, intensity, snr, h, v.
  Bytes& record(float x, float y, float z, uint16_t intensity, uint16_t snr, uint16_t h,
                uint16_t v) {
    return f32(x).f32(y).f32(z).u16(intensity).u16(snr).u16(h).u16(v);
  }
  Bytes& rgb(uint8_t r, uint8_t g, uint8_t b) { return u8(r).u8(g).u8(b); }

  const std::string& str() const { return s_; }
  size_t size() const { return s_.size(); }

 private:
  std::string s_;
};

}  // namespace test
}  // namespace hull_modelling
