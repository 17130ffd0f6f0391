#include "hull_modelling/leica/sdb.h"

#include <algorithm>
#include <cstring>
#include <sstream>
#include <thread>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "mapped_file.h"
#include "parallel.h"

namespace hull_modelling {
namespace leica {

using common::FormatError;

namespace {

constexpr SdbLayout kAllLayouts[] = {SdbLayout::kHeader520Record20, SdbLayout::kHeader504Record20,
                                     SdbLayout::kHeader520Record23Rgb,
                                     SdbLayout::kHeader520Record24Rgb};

constexpr size_t kBaseRecordBytes = 20;
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "SDB records are copied as little endian");
static_assert(sizeof(Eigen::Vector3f) == 12 && sizeof(common::Rgb) == 3, "packed point types");
constexpr char kHeaderTag[] = "hull_modelling SDB";

// Bits of a float32 whose exponent is all ones: NaN or infinity.
constexpr uint32_t kExponentMask = 0x7f800000u;

}  // namespace

size_t sdbHeaderBytes(SdbLayout layout) {
  return layout == SdbLayout::kHeader504Record20 ? 504 : 520;
}

size_t sdbRecordBytes(SdbLayout layout) {
  switch (layout) {
    case SdbLayout::kHeader520Record20:
    case SdbLayout::kHeader504Record20:
      return 20;
    case SdbLayout::kHeader520Record23Rgb:
      return 23;
    case SdbLayout::kHeader520Record24Rgb:
      return 24;
  }
  return 20;
}

bool sdbHasColour(SdbLayout layout) { return sdbRecordBytes(layout) > kBaseRecordBytes; }

std::string toString(SdbLayout layout) {
  std::string s =
      std::to_string(sdbHeaderBytes(layout)) + "+" + std::to_string(sdbRecordBytes(layout));
  if (sdbHasColour(layout)) s += " rgb";
  return s;
}

void ScanPoints::resize(size_t n, bool colour) {
  xyz.resize(n);
  intensity.resize(n);
  snr.resize(n);
  h_index.resize(n);
  v_index.resize(n);
  colors.resize(colour ? n : 0);
}

void ScanPoints::push_back(const Eigen::Vector3f& p, uint16_t intensity_value, uint16_t snr_value,
                           uint16_t h, uint16_t v, const std::optional<common::Rgb>& colour) {
  if (!empty() && colour.has_value() != hasColour()) {
    throw FormatError("scan point " + std::to_string(size()) +
                      (colour ? " has a colour but the scan has none"
                              : " has no colour but the scan has colours"));
  }
  xyz.push_back(p);
  intensity.push_back(intensity_value);
  snr.push_back(snr_value);
  h_index.push_back(h);
  v_index.push_back(v);
  if (colour) colors.push_back(*colour);
}

void ScanPoints::validate() const {
  const size_t n = xyz.size();
  auto check = [n](size_t size, const char* what) {
    if (size != n) {
      throw FormatError("scan points: " + std::string(what) + " has " + std::to_string(size) +
                        " values for " + std::to_string(n) + " points");
    }
  };
  check(intensity.size(), "intensity");
  check(snr.size(), "snr");
  check(h_index.size(), "h_index");
  check(v_index.size(), "v_index");
  if (!colors.empty()) check(colors.size(), "colors");
}

SdbLayout chooseSdbLayout(uint64_t file_size, std::optional<bool> colour,
                          std::optional<uint64_t> expected_points, const std::string& name) {
  auto fits = [file_size](SdbLayout l) {
    return file_size >= sdbHeaderBytes(l) &&
           (file_size - sdbHeaderBytes(l)) % sdbRecordBytes(l) == 0;
  };
  auto count = [file_size](SdbLayout l) {
    return (file_size - sdbHeaderBytes(l)) / sdbRecordBytes(l);
  };
  auto flagOk = [colour](SdbLayout l) { return !colour || sdbHasColour(l) == *colour; };
  const std::string what = name + ": " + std::to_string(file_size) + "-byte SDB file";

  std::vector<SdbLayout> fitting, matching;
  size_t smallest_header = 0;
  for (SdbLayout l : kAllLayouts) {
    if (flagOk(l) && (smallest_header == 0 || sdbHeaderBytes(l) < smallest_header)) {
      smallest_header = sdbHeaderBytes(l);
    }
    if (!fits(l)) continue;
    fitting.push_back(l);
    if (flagOk(l)) matching.push_back(l);
  }
  const std::string kind = !colour ? "" : *colour ? " with colour" : " without colour";
  if (matching.empty() && file_size < smallest_header) {
    throw FormatError(what + " is truncated: shorter than the " + std::to_string(smallest_header) +
                      "-byte header of an SDB" + kind);
  }
  if (fitting.empty()) {
    throw FormatError(what +
                      " has the wrong size: it is no 504- or 520-byte header plus whole 20-, 23- "
                      "or 24-byte records (truncated, or not an SDB)");
  }
  if (matching.empty()) {
    throw FormatError(what + " is inconsistent with the XML: it says the scan has " +
                      (*colour ? "colour" : "no colour") + " but the size fits only " +
                      toString(fitting.front()) + " records");
  }
  if (expected_points) {
    std::vector<SdbLayout> counted;
    for (SdbLayout l : matching) {
      if (count(l) == *expected_points) counted.push_back(l);
    }
    if (counted.empty()) {
      throw FormatError(what + " is inconsistent with the XML: it holds " +
                        std::to_string(count(matching.front())) + " points of " +
                        toString(matching.front()) + " but the XML declares " +
                        std::to_string(*expected_points));
    }
    matching = counted;
  }
  for (SdbLayout l : matching) {
    if (count(l) != count(matching.front())) {
      std::ostringstream s;
      s << what << " is ambiguous: its size fits";
      for (size_t k = 0; k < matching.size(); ++k) {
        s << (k ? " and " : " ") << toString(matching[k]) << " (" << count(matching[k])
          << " points)";
      }
      s << ", and the XML states no " << (colour ? "point count" : "colour flag or point count");
      throw FormatError(s.str());
    }
  }
  return matching.front();
}

namespace {

// Decodes records [begin, end) of the data after the header into `out`, which
// is already sized; returns whether a coordinate is NaN or infinite.
template <bool kColour>
bool decodeRange(const uint8_t* records, size_t step, size_t begin, size_t end, ScanPoints* out) {
  const uint8_t* p = records + begin * step;
  float* xyz = out->xyz.empty() ? nullptr : out->xyz.front().data();
  uint16_t* intensity = out->intensity.data();
  uint16_t* snr = out->snr.data();
  uint16_t* h_index = out->h_index.data();
  uint16_t* v_index = out->v_index.data();
  common::Rgb* colors = out->colors.data();
  uint32_t non_finite = 0;
  // Branch-free: a bad coordinate is only noted here and located by the caller.
  for (size_t i = begin; i < end; ++i, p += step) {
    uint32_t c[3];
    std::memcpy(c, p, 12);
    std::memcpy(xyz + 3 * i, c, 12);
    non_finite |= ((c[0] & kExponentMask) == kExponentMask) |
                  ((c[1] & kExponentMask) == kExponentMask) |
                  ((c[2] & kExponentMask) == kExponentMask);
    std::memcpy(intensity + i, p + 12, 2);
    std::memcpy(snr + i, p + 14, 2);
    std::memcpy(h_index + i, p + 16, 2);
    std::memcpy(v_index + i, p + 18, 2);
    if (kColour) std::memcpy(colors + i, p + 20, 3);
  }
  return non_finite != 0;
}

}  // namespace

ScanPoints decodeSdb(const uint8_t* data, size_t size, SdbLayout layout, const std::string& name) {
  const size_t header = sdbHeaderBytes(layout);
  const size_t step = sdbRecordBytes(layout);
  if (size < header || (size - header) % step != 0) {
    throw FormatError(name + ": " + std::to_string(size) + " bytes are not a " +
                      std::to_string(header) + "-byte header plus whole " + std::to_string(step) +
                      "-byte records");
  }
  const size_t n = (size - header) / step;
  const bool colour = sdbHasColour(layout);
  const uint8_t* records = data + header;
  ScanPoints out;
  const size_t threads = threadsFor(n);
  auto sizeRest = [&] {
    sizeForOutput(&out.intensity, n);
    sizeForOutput(&out.snr, n);
    sizeForOutput(&out.h_index, n);
    sizeForOutput(&out.v_index, n);
    if (colour) sizeForOutput(&out.colors, n);
  };
  if (threads == 1) {
    sizeForOutput(&out.xyz, n);
    sizeRest();
  } else {
    // The positions are about half of the output: allocate them beside the rest.
    std::thread positions([&] { sizeForOutput(&out.xyz, n); });
    sizeRest();
    positions.join();
  }
  std::vector<char> bad(threads, 0);
  parallelRanges(n, threads, [&](size_t begin, size_t end, size_t t) {
    bad[t] = colour ? decodeRange<true>(records, step, begin, end, &out)
                    : decodeRange<false>(records, step, begin, end, &out);
  });
  const bool non_finite = std::find(bad.begin(), bad.end(), 1) != bad.end();
  if (non_finite) {
    for (size_t i = 0; i < n; ++i) {
      if (!out.xyz[i].allFinite()) {
        throw FormatError(name + ": point " + std::to_string(i) + " (byte " +
                          std::to_string(header + i * step) + ") has a NaN or infinite coordinate");
      }
    }
  }
  return out;
}

SdbFile readSdb(const std::string& path, std::optional<bool> colour,
                std::optional<uint64_t> expected_points) {
  const MappedFile file(path);
  SdbFile out;
  out.layout = chooseSdbLayout(file.size(), colour, expected_points, path);
  out.points = decodeSdb(file.data(), file.size(), out.layout, path);
  return out;
}

namespace {

void checkEncodable(const ScanPoints& points, SdbLayout layout) {
  points.validate();
  if (points.hasColour() != sdbHasColour(layout) && !points.empty()) {
    throw FormatError(std::string("SDB layout ") + toString(layout) + " cannot hold points " +
                      (points.hasColour() ? "with" : "without") + " colour");
  }
}

// Header tag and zeros, as many bytes as the layout's header.
std::vector<uint8_t> encodeHeader(SdbLayout layout) {
  std::vector<uint8_t> header(sdbHeaderBytes(layout), 0);
  std::memcpy(header.data(), kHeaderTag, sizeof(kHeaderTag));
  return header;
}

// Records [begin, end) into `out`, which holds (end - begin) records.
void encodeRecords(const ScanPoints& points, SdbLayout layout, size_t begin, size_t end,
                   uint8_t* out) {
  const size_t step = sdbRecordBytes(layout);
  std::memset(out, 0, (end - begin) * step);
  for (size_t i = begin; i < end; ++i, out += step) {
    std::memcpy(out, points.xyz[i].data(), 12);
    std::memcpy(out + 12, &points.intensity[i], 2);
    std::memcpy(out + 14, &points.snr[i], 2);
    std::memcpy(out + 16, &points.h_index[i], 2);
    std::memcpy(out + 18, &points.v_index[i], 2);
    if (step > kBaseRecordBytes) std::memcpy(out + 20, &points.colors[i], 3);
  }
}

}  // namespace

std::vector<uint8_t> encodeSdb(const ScanPoints& points, SdbLayout layout) {
  checkEncodable(points, layout);
  std::vector<uint8_t> bytes = encodeHeader(layout);
  const size_t header = bytes.size();
  bytes.resize(header + points.size() * sdbRecordBytes(layout));
  encodeRecords(points, layout, 0, points.size(), bytes.data() + header);
  return bytes;
}

void writeSdb(const std::string& path, const ScanPoints& points, SdbLayout layout) {
  checkEncodable(points, layout);
  common::writeFileAtomically(path, [&](std::ostream& out) {
    const std::vector<uint8_t> header = encodeHeader(layout);
    out.write(reinterpret_cast<const char*>(header.data()),
              static_cast<std::streamsize>(header.size()));
    constexpr size_t kChunk = 1 << 16;
    std::vector<uint8_t> buffer(kChunk * sdbRecordBytes(layout));
    for (size_t begin = 0; begin < points.size() && out; begin += kChunk) {
      const size_t end = std::min(points.size(), begin + kChunk);
      encodeRecords(points, layout, begin, end, buffer.data());
      out.write(reinterpret_cast<const char*>(buffer.data()),
                static_cast<std::streamsize>((end - begin) * sdbRecordBytes(layout)));
    }
  });
}

}  // namespace leica
}  // namespace hull_modelling
