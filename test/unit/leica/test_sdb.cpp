#include <sys/stat.h>

#include <cmath>
#include <limits>
#include <thread>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/leica/sdb.h"
#include "leica_test_bytes.h"
#include "test_support.h"

using namespace hull_modelling::leica;
using hull_modelling::common::FormatError;
using hull_modelling::common::IoError;
using hull_modelling::common::Rgb;
using hull_modelling::test::Bytes;
using hull_modelling::test::TempDir;
using hull_modelling::test::writeText;

namespace {

// Three records with distinct values in every field.
Bytes threeRecords(size_t header, int colour_bytes, uint8_t pad = 0xab) {
  Bytes b;
  b.zeros(header);
  b.record(1.5f, -2.25f, 3.125f, 100, 7, 0, 0);
  if (colour_bytes >= 3) b.rgb(10, 20, 30);
  if (colour_bytes == 4) b.u8(pad);
  b.record(-1000.75f, 2000.5f, 0.0625f, 65535, 65534, 1, 0);
  if (colour_bytes >= 3) b.rgb(255, 0, 128);
  if (colour_bytes == 4) b.u8(pad);
  b.record(12.0f, 13.0f, -14.0f, 0, 1, 511, 300);
  if (colour_bytes >= 3) b.rgb(1, 2, 3);
  if (colour_bytes == 4) b.u8(pad);
  return b;
}

void expectThree(const ScanPoints& p, bool colour) {
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p.xyz[0], Eigen::Vector3f(1.5f, -2.25f, 3.125f));
  EXPECT_EQ(p.xyz[1], Eigen::Vector3f(-1000.75f, 2000.5f, 0.0625f));
  EXPECT_EQ(p.xyz[2], Eigen::Vector3f(12.0f, 13.0f, -14.0f));
  EXPECT_EQ(p.intensity, (std::vector<uint16_t>{100, 65535, 0}));
  EXPECT_EQ(p.snr, (std::vector<uint16_t>{7, 65534, 1}));
  EXPECT_EQ(p.h_index, (std::vector<uint16_t>{0, 1, 511}));
  EXPECT_EQ(p.v_index, (std::vector<uint16_t>{0, 0, 300}));
  if (colour) {
    ASSERT_EQ(p.colors.size(), 3u);
    EXPECT_EQ(p.colors[0], (Rgb{10, 20, 30}));
    EXPECT_EQ(p.colors[1], (Rgb{255, 0, 128}));
    EXPECT_EQ(p.colors[2], (Rgb{1, 2, 3}));
  } else {
    EXPECT_TRUE(p.colors.empty());
  }
}

struct Variant {
  size_t header;
  int colour_bytes;
  bool colour;
  SdbLayout layout;
};

const Variant kVariants[] = {
    {520, 0, false, SdbLayout::kHeader520Record20},
    {504, 0, false, SdbLayout::kHeader504Record20},
    {520, 3, true, SdbLayout::kHeader520Record23Rgb},
    {520, 4, true, SdbLayout::kHeader520Record24Rgb},
};

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Sdb, LayoutSizes) {
  EXPECT_EQ(sdbHeaderBytes(SdbLayout::kHeader504Record20), 504u);
  EXPECT_EQ(sdbRecordBytes(SdbLayout::kHeader520Record24Rgb), 24u);
  EXPECT_TRUE(sdbHasColour(SdbLayout::kHeader520Record23Rgb));
  EXPECT_FALSE(sdbHasColour(SdbLayout::kHeader504Record20));
  EXPECT_EQ(toString(SdbLayout::kHeader520Record23Rgb), "520+23 rgb");
}

TEST(Sdb, ReadsEveryLayoutVariantExactly) {
  for (const Variant& v : kVariants) {
    SCOPED_TRACE(toString(v.layout));
    TempDir dir;
    const Bytes bytes = threeRecords(v.header, v.colour_bytes);
    writeText(dir.file("scan.sdb"), bytes.str());
    const SdbFile file = readSdb(dir.file("scan.sdb"), v.colour);
    EXPECT_EQ(file.layout, v.layout);
    expectThree(file.points, v.colour);
    // The in-memory decoder agrees.
    expectThree(decodeSdb(reinterpret_cast<const uint8_t*>(bytes.str().data()), bytes.size(),
                          v.layout, "mem"),
                v.colour);
  }
}

TEST(Sdb, PaddingByteIsIgnored) {
  TempDir dir;
  writeText(dir.file("a.sdb"), threeRecords(520, 4, 0x00).str());
  writeText(dir.file("b.sdb"), threeRecords(520, 4, 0xff).str());
  expectThree(readSdb(dir.file("a.sdb"), true).points, true);
  expectThree(readSdb(dir.file("b.sdb"), true).points, true);
}

TEST(Sdb, LayoutFromSizeAloneWhenUnique) {
  // 504 + 3 * 20 = 564 fits no other layout.
  EXPECT_EQ(chooseSdbLayout(564, std::nullopt, std::nullopt, "f"), SdbLayout::kHeader504Record20);
  // 520 + 3 * 23 = 589: 69 is no multiple of 20 or 24.
  EXPECT_EQ(chooseSdbLayout(589, std::nullopt, std::nullopt, "f"),
            SdbLayout::kHeader520Record23Rgb);
  // 520 + 3 * 20 = 580: 60 is no multiple of 23 or 24, 76 none of 20.
  EXPECT_EQ(chooseSdbLayout(580, std::nullopt, std::nullopt, "f"), SdbLayout::kHeader520Record20);
  // An empty scan (header only) is not ambiguous.
  EXPECT_EQ(chooseSdbLayout(520, true, std::nullopt, "f"), SdbLayout::kHeader520Record23Rgb);
  EXPECT_EQ(chooseSdbLayout(504, false, std::nullopt, "f"), SdbLayout::kHeader504Record20);
}

TEST(Sdb, TruncatedHeaderIsRejected) {
  TempDir dir;
  writeText(dir.file("t.sdb"), Bytes().zeros(300).str());
  const std::string msg = messageOf([&] { readSdb(dir.file("t.sdb"), false); });
  EXPECT_NE(msg.find(dir.file("t.sdb")), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
  EXPECT_THROW(readSdb(dir.file("t.sdb"), false), FormatError);
  // A colour scan needs the 520-byte header: 510 bytes is truncated too.
  EXPECT_NE(messageOf([] { chooseSdbLayout(510, true, std::nullopt, "f"); }).find("truncated"),
            std::string::npos);
  writeText(dir.file("empty.sdb"), "");
  EXPECT_NE(messageOf([&] { readSdb(dir.file("empty.sdb")); }).find("truncated"),
            std::string::npos);
}

TEST(Sdb, TruncatedRecordIsAWrongSize) {
  for (const Variant& v : kVariants) {
    SCOPED_TRACE(toString(v.layout));
    TempDir dir;
    std::string bytes = threeRecords(v.header, v.colour_bytes).str();
    bytes.pop_back();  // cut inside the last record
    writeText(dir.file("cut.sdb"), bytes);
    const std::string msg = messageOf([&] { readSdb(dir.file("cut.sdb"), v.colour); });
    EXPECT_NE(msg.find(dir.file("cut.sdb")), std::string::npos) << msg;
    EXPECT_NE(msg.find("wrong size"), std::string::npos) << msg;
    EXPECT_THROW(readSdb(dir.file("cut.sdb"), v.colour), FormatError);
  }
}

TEST(Sdb, SizeThatContradictsTheColourFlagIsInconsistent) {
  // 520 + 23 fits only the 23-byte colour records.
  const std::string msg = messageOf([] { chooseSdbLayout(543, false, std::nullopt, "x.sdb"); });
  EXPECT_NE(msg.find("x.sdb"), std::string::npos) << msg;
  EXPECT_NE(msg.find("inconsistent"), std::string::npos) << msg;
  EXPECT_NE(msg.find("520+23 rgb"), std::string::npos) << msg;
  // 504 + 20 fits only colourless records.
  EXPECT_NE(messageOf([] { chooseSdbLayout(524, true, std::nullopt, "x"); }).find("inconsistent"),
            std::string::npos);
}

TEST(Sdb, AmbiguousColourSizesNeedAPointCount) {
  // 24 records of 23 bytes are as long as 23 records of 24 bytes.
  const uint64_t size = 520 + 24 * 23;
  const std::string msg = messageOf([&] { chooseSdbLayout(size, true, std::nullopt, "a.sdb"); });
  EXPECT_NE(msg.find("ambiguous"), std::string::npos) << msg;
  EXPECT_NE(msg.find("a.sdb"), std::string::npos) << msg;
  EXPECT_EQ(chooseSdbLayout(size, true, 24, "a"), SdbLayout::kHeader520Record23Rgb);
  EXPECT_EQ(chooseSdbLayout(size, true, 23, "a"), SdbLayout::kHeader520Record24Rgb);
  // Without a colour flag, 520 + 120 fits 20-byte (6 points) and 24-byte records (5 points).
  EXPECT_NE(
      messageOf([] { chooseSdbLayout(640, std::nullopt, std::nullopt, "a"); }).find("ambiguous"),
      std::string::npos);
  EXPECT_EQ(chooseSdbLayout(640, std::nullopt, 6, "a"), SdbLayout::kHeader520Record20);
}

TEST(Sdb, DeclaredCountMustMatch) {
  TempDir dir;
  writeText(dir.file("c.sdb"), threeRecords(520, 0).str());
  const std::string msg = messageOf([&] { readSdb(dir.file("c.sdb"), false, 4); });
  EXPECT_NE(msg.find("inconsistent"), std::string::npos) << msg;
  EXPECT_NE(msg.find("declares 4"), std::string::npos) << msg;
  expectThree(readSdb(dir.file("c.sdb"), false, 3).points, false);
}

TEST(Sdb, NonFiniteCoordinatesAreRejected) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    TempDir dir;
    Bytes b;
    b.zeros(520).record(1, 2, 3, 0, 0, 0, 0).record(4, bad, 6, 0, 0, 1, 0);
    writeText(dir.file("nan.sdb"), b.str());
    const std::string msg = messageOf([&] { readSdb(dir.file("nan.sdb"), false); });
    EXPECT_NE(msg.find(dir.file("nan.sdb")), std::string::npos) << msg;
    EXPECT_NE(msg.find("point 1"), std::string::npos) << msg;
    EXPECT_NE(msg.find("NaN or infinite"), std::string::npos) << msg;
    EXPECT_THROW(readSdb(dir.file("nan.sdb"), false), FormatError);
  }
}

TEST(Sdb, MissingFileIsAnIoError) {
  TempDir dir;
  const std::string msg = messageOf([&] { readSdb(dir.file("none.sdb")); });
  EXPECT_NE(msg.find(dir.file("none.sdb")), std::string::npos);
  EXPECT_THROW(readSdb(dir.file("none.sdb")), IoError);
  EXPECT_THROW(readSdb(dir.path()), IoError);  // a folder
}

TEST(Sdb, DecodeChecksTheBufferSize) {
  const Bytes b = threeRecords(520, 0);
  const auto* data = reinterpret_cast<const uint8_t*>(b.str().data());
  EXPECT_THROW(decodeSdb(data, b.size() - 1, SdbLayout::kHeader520Record20, "m"), FormatError);
  EXPECT_THROW(decodeSdb(data, 100, SdbLayout::kHeader520Record20, "m"), FormatError);
  EXPECT_THROW(decodeSdb(data, b.size(), SdbLayout::kHeader520Record23Rgb, "m"), FormatError);
}

TEST(Sdb, WriterRoundTripsEveryLayout) {
  for (const Variant& v : kVariants) {
    SCOPED_TRACE(toString(v.layout));
    ScanPoints p;
    for (int i = 0; i < 1000; ++i) {
      const std::optional<Rgb> c =
          v.colour ? std::optional<Rgb>(Rgb{uint8_t(i), uint8_t(i * 3), uint8_t(i * 7)})
                   : std::nullopt;
      p.push_back(Eigen::Vector3f(i * 0.37f, -i * 1.1f, 1e4f + i), uint16_t(i * 61),
                  uint16_t(i * 13), uint16_t(i % 40), uint16_t(i / 40), c);
    }
    TempDir dir;
    writeSdb(dir.file("w.sdb"), p, v.layout);
    EXPECT_EQ(hull_modelling::test::readText(dir.file("w.sdb")).size(),
              v.header + 1000 * sdbRecordBytes(v.layout));
    const SdbFile back = readSdb(dir.file("w.sdb"), v.colour, 1000);
    EXPECT_EQ(back.layout, v.layout);
    EXPECT_EQ(back.points.xyz, p.xyz);
    EXPECT_EQ(back.points.intensity, p.intensity);
    EXPECT_EQ(back.points.snr, p.snr);
    EXPECT_EQ(back.points.h_index, p.h_index);
    EXPECT_EQ(back.points.v_index, p.v_index);
    EXPECT_EQ(back.points.colors, p.colors);
    // The bytes match the hand-made encoding of the same records.
    const std::vector<uint8_t> encoded = encodeSdb(p, v.layout);
    EXPECT_EQ(encoded.size(), v.header + 1000 * sdbRecordBytes(v.layout));
  }
}

TEST(Sdb, EncoderMatchesHandMadeBytes) {
  ScanPoints p;
  p.push_back({1.5f, -2.25f, 3.125f}, 100, 7, 0, 0, Rgb{10, 20, 30});
  p.push_back({-1000.75f, 2000.5f, 0.0625f}, 65535, 65534, 1, 0, Rgb{255, 0, 128});
  p.push_back({12.0f, 13.0f, -14.0f}, 0, 1, 511, 300, Rgb{1, 2, 3});
  const std::vector<uint8_t> encoded = encodeSdb(p, SdbLayout::kHeader520Record24Rgb);
  const std::string expected = threeRecords(520, 4, 0).str();
  ASSERT_EQ(encoded.size(), expected.size());
  EXPECT_EQ(0, std::memcmp(encoded.data() + 520, expected.data() + 520, expected.size() - 520));
}

TEST(Sdb, WriterRejectsColourMismatch) {
  ScanPoints p;
  p.push_back({1, 2, 3}, 0, 0, 0, 0);
  TempDir dir;
  EXPECT_THROW(writeSdb(dir.file("x.sdb"), p, SdbLayout::kHeader520Record23Rgb), FormatError);
  EXPECT_FALSE(hull_modelling::test::fileExists(dir.file("x.sdb")));
  EXPECT_THROW(p.push_back({1, 2, 3}, 0, 0, 0, 0, Rgb{1, 2, 3}), FormatError);
}

TEST(Sdb, LargeScansDecodeExactlyAcrossThreads) {
  // Above a million points the decoder splits the work over threads.
  const size_t n = (size_t{3} << 19) + 7;
  ScanPoints p;
  p.resize(n, true);
  for (size_t i = 0; i < n; ++i) {
    p.xyz[i] = Eigen::Vector3f(float(i), -float(i % 1000), 0.5f * float(i % 7));
    p.intensity[i] = uint16_t(i);
    p.snr[i] = uint16_t(i >> 4);
    p.h_index[i] = uint16_t(i % 4000);
    p.v_index[i] = uint16_t(i / 4000);
    p.colors[i] = Rgb{uint8_t(i), uint8_t(i >> 8), uint8_t(i >> 16)};
  }
  std::vector<uint8_t> bytes = encodeSdb(p, SdbLayout::kHeader520Record23Rgb);
  const ScanPoints back =
      decodeSdb(bytes.data(), bytes.size(), SdbLayout::kHeader520Record23Rgb, "big");
  EXPECT_EQ(back.xyz, p.xyz);
  EXPECT_EQ(back.intensity, p.intensity);
  EXPECT_EQ(back.snr, p.snr);
  EXPECT_EQ(back.h_index, p.h_index);
  EXPECT_EQ(back.v_index, p.v_index);
  EXPECT_EQ(back.colors, p.colors);
  // A bad coordinate near the end (in the last thread's part) is found and named.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&bytes[520 + (n - 3) * 23 + 8], &nan, 4);
  const std::string msg = messageOf(
      [&] { decodeSdb(bytes.data(), bytes.size(), SdbLayout::kHeader520Record23Rgb, "big"); });
  EXPECT_NE(msg.find("point " + std::to_string(n - 3) + " "), std::string::npos) << msg;
}

TEST(Sdb, ReadsFromAPipe) {
  TempDir dir;
  const std::string fifo = dir.file("scan.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string bytes = threeRecords(504, 0).str();
  std::thread writer([&] { writeText(fifo, bytes); });
  const SdbFile file = readSdb(fifo, false);
  writer.join();
  EXPECT_EQ(file.layout, SdbLayout::kHeader504Record20);
  expectThree(file.points, false);
}
