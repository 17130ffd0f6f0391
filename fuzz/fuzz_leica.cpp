// libFuzzer target for the Leica readers. The first byte picks the reader: a
// multiple of 4 (as '<' is) parses the whole input as export XML; 1, 2 or 3 mod
// 4 decode the rest as an SDB file with no colour flag, without or with colour.
// Besides not crashing, the readers' output must survive the writers: the XML
// written back parses to the same structure, the SDB re-encodes to its records.

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "hull_modelling/common/error.h"
#include "hull_modelling/leica/conversion.h"
#include "hull_modelling/leica/export.h"
#include "hull_modelling/leica/sdb.h"

using namespace hull_modelling;

namespace {

void fail(const char* what) {
  std::fprintf(stderr, "fuzz_leica: %s\n", what);
  std::abort();
}

void fuzzXml(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const leica::Export e = leica::parseExportXml(text, "/nonexistent", "fuzz.xml");
  leica::Export again;
  try {
    again = leica::parseExportXml(leica::exportXml(e), "/nonexistent", "rewritten.xml");
  } catch (const common::Error& error) {
    std::fprintf(stderr, "fuzz_leica: %s\n", error.what());
    fail("the written XML does not parse");
  }
  if (again.points.size() != e.points.size() || again.setups.size() != e.setups.size() ||
      again.scanCount() != e.scanCount()) {
    fail("the written XML parses to a different structure");
  }
  for (size_t i = 0; i < e.points.size(); ++i) {
    if (again.points[i].position != e.points[i].position) fail("a point moved");
  }
}

void fuzzSdb(const uint8_t* data, size_t size, int mode) {
  const std::optional<bool> colour = mode == 1 ? std::nullopt : std::optional<bool>(mode == 3);
  const leica::SdbLayout layout = leica::chooseSdbLayout(size, colour, std::nullopt, "fuzz.sdb");
  const leica::ScanPoints points = leica::decodeSdb(data, size, layout, "fuzz.sdb");
  const size_t header = leica::sdbHeaderBytes(layout), step = leica::sdbRecordBytes(layout);
  if (header + points.size() * step != size) fail("point count does not match the size");
  const std::vector<uint8_t> bytes = leica::encodeSdb(points, layout);
  if (bytes.size() != size) fail("re-encoded size differs");
  for (size_t i = 0; i < points.size(); ++i) {
    // Every byte of a record but the padding byte of the 24-byte layout.
    const size_t used = std::min<size_t>(step, 23);
    if (std::memcmp(&bytes[header + i * step], data + header + i * step, used) != 0) {
      fail("re-encoded record differs");
    }
  }
  const common::TriangleMesh mesh =
      leica::gridMesh(points, Eigen::Vector3d(1e6, 2e6, 300), Eigen::Vector3d(1e6, 2e6, 0));
  mesh.validate();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const int mode = data[0] % 4;
  try {
    if (mode == 0) {
      fuzzXml(data, size);
    } else {
      fuzzSdb(data + 1, size - 1, mode);
    }
  } catch (const common::Error&) {
    // Rejected input: the documented outcome.
  }
  return 0;
}
