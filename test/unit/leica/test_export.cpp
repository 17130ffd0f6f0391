#include <sys/stat.h>

#include <cmath>

#include <gtest/gtest.h>

#include "hull_modelling/common/error.h"
#include "hull_modelling/leica/export.h"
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

// A hand-written export in the shape seen in the field: default LandXML
// namespace, prefixed HeXML, the station given by reference, a scan in a
// subfolder with a Windows-style location.
const char* kExport = R"(<?xml version="1.0" encoding="UTF-8"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2"
         xmlns:hx="http://xml.hexagon.com/schema/HeXML-1.8" version="1.2">
  <Units><Metric linearUnit="meter"/></Units>
  <CgPoints>
    <CgPoint name="STN1" timeStamp="2024-05-01T10:20:30">1200000.25 2600000.5 412.125</CgPoint>
    <CgPoint name="REF1">1200010 2600020 413</CgPoint>
    <CgPoint pntRef="REF1"/>
  </CgPoints>
  <Survey>
    <InstrumentSetup id="setup1" stationName="STN1" instrumentHeight="1.625">
      <InstrumentPoint pntRef="STN1"/>
      <Scan name="bow" startTime="2024-05-01T10:30:00.5Z" panorama="TRUE" numberOfPoints="3">
        <DocFileRef name="bow.sdb" location="scans\sub"/>
      </Scan>
      <Scan name="stern" startTime="2024-05-01T12:30:00+02:00" colour="false">
        <DocFileRef name="stern.sdb" location=""/>
      </Scan>
    </InstrumentSetup>
  </Survey>
  <hx:HexagonLandXML>
    <hx:Point uniqueID="CP7" class="reference" timeStamp="2024-05-01T09:00:00Z">
      <hx:Coordinates><hx:Local><hx:Grid e="2600001.5" n="1200002.5" hghthO="410.75"/></hx:Local>
      </hx:Coordinates>
    </hx:Point>
    <hx:Point uniqueID="REF1" class="measured">
      <hx:Coordinates><hx:Local><hx:Grid e="2600020" n="1200010" hghthO="413"/></hx:Local>
      </hx:Coordinates>
    </hx:Point>
    <hx:Point uniqueID="GPS1"><hx:Coordinates><hx:WGS84 lat="1" lon="2"/></hx:Coordinates>
    </hx:Point>
  </hx:HexagonLandXML>
</LandXML>
)";

void writeHandMadeExport(const TempDir& dir) {
  ::mkdir(dir.file("scans").c_str(), 0755);
  ::mkdir(dir.file("scans/sub").c_str(), 0755);
  Bytes bow;
  bow.zeros(520);
  bow.record(1, 2, 3, 10, 11, 0, 0).rgb(1, 2, 3);
  bow.record(4, 5, 6, 20, 21, 1, 0).rgb(4, 5, 6);
  bow.record(7, 8, 9, 30, 31, 0, 1).rgb(7, 8, 9);
  writeText(dir.file("scans/sub/bow.sdb"), bow.str());
  Bytes stern;
  stern.zeros(504).record(-1, -2, -3, 5, 6, 7, 8);
  writeText(dir.file("stern.sdb"), stern.str());
  writeText(dir.file("export.xml"), kExport);
}

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// The hand-made export with `from` replaced by `to` in its XML.
std::string variant(const std::string& from, const std::string& to) {
  std::string xml = kExport;
  const size_t at = xml.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return xml.replace(at, from.size(), to);
}

}  // namespace

TEST(LeicaExport, ReadsAHandMadeExport) {
  TempDir dir;
  writeHandMadeExport(dir);
  const Export e = readExport(dir.file("export.xml"));

  ASSERT_EQ(e.points.size(), 3u);  // STN1, REF1 (merged with its HeXML twin), CP7
  const SurveyedPoint* stn = e.findPoint("STN1");
  ASSERT_NE(stn, nullptr);
  EXPECT_EQ(stn->position, Eigen::Vector3d(2600000.5, 1200000.25, 412.125));  // E N H
  EXPECT_EQ(stn->stamp, 1714558830.0);
  const SurveyedPoint* ref = e.findPoint("REF1");
  ASSERT_NE(ref, nullptr);
  EXPECT_EQ(ref->point_class, "measured");
  const SurveyedPoint* cp = e.findPoint("CP7");
  ASSERT_NE(cp, nullptr);
  EXPECT_EQ(cp->position, Eigen::Vector3d(2600001.5, 1200002.5, 410.75));
  EXPECT_EQ(cp->point_class, "reference");
  EXPECT_EQ(cp->stamp, 1714554000.0);
  EXPECT_EQ(e.findPoint("GPS1"), nullptr);  // no local grid coordinates

  ASSERT_EQ(e.setups.size(), 1u);
  const InstrumentSetup& s = e.setups[0];
  EXPECT_EQ(s.id, "setup1");
  EXPECT_EQ(s.station_name, "STN1");
  EXPECT_EQ(s.station, stn->position);
  EXPECT_EQ(s.instrument_height, 1.625);
  EXPECT_EQ(s.origin(), Eigen::Vector3d(2600000.5, 1200000.25, 413.75));
  EXPECT_EQ(e.defaultOrigin(), s.origin());
  ASSERT_EQ(s.scans.size(), 2u);

  const Scan& bow = s.scans[0];
  EXPECT_EQ(bow.name, "bow");
  EXPECT_EQ(bow.start_time, 1714559400.5);
  EXPECT_EQ(bow.colour, std::optional<bool>(true));
  EXPECT_EQ(bow.declared_points, std::optional<uint64_t>(3));
  EXPECT_EQ(bow.file, "scans/sub/bow.sdb");
  EXPECT_EQ(bow.path, dir.file("scans/sub/bow.sdb"));
  EXPECT_TRUE(bow.loaded);
  EXPECT_EQ(bow.layout, SdbLayout::kHeader520Record23Rgb);
  ASSERT_EQ(bow.points.size(), 3u);
  EXPECT_EQ(bow.points.xyz[1], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(bow.points.intensity[2], 30);
  EXPECT_EQ(bow.points.snr[2], 31);
  EXPECT_EQ(bow.points.v_index[2], 1);
  EXPECT_EQ(bow.points.colors[1], (Rgb{4, 5, 6}));

  const Scan& stern = s.scans[1];
  EXPECT_EQ(stern.start_time, 1714559400.0);
  EXPECT_EQ(stern.colour, std::optional<bool>(false));
  EXPECT_EQ(stern.layout, SdbLayout::kHeader504Record20);
  ASSERT_EQ(stern.points.size(), 1u);
  EXPECT_EQ(stern.points.xyz[0], Eigen::Vector3f(-1, -2, -3));
  EXPECT_EQ(stern.points.h_index[0], 7);
  EXPECT_EQ(e.scanPointCount(), 4u);
  EXPECT_EQ(e.findScan("stern").second, &stern);
}

TEST(LeicaExport, OptionsSelectWhatIsRead) {
  TempDir dir;
  writeHandMadeExport(dir);
  ReadOptions xml_only;
  xml_only.load_points = false;
  const Export a = readExport(dir.file("export.xml"), xml_only);
  EXPECT_EQ(a.scanCount(), 2u);
  EXPECT_EQ(a.scanPointCount(), 0u);
  EXPECT_FALSE(a.setups[0].scans[0].loaded);

  ReadOptions one;
  one.only_scan = "stern";
  ::unlink(dir.file("scans/sub/bow.sdb").c_str());  // not needed for "stern"
  const Export b = readExport(dir.file("export.xml"), one);
  EXPECT_FALSE(b.setups[0].scans[0].loaded);
  EXPECT_TRUE(b.setups[0].scans[1].loaded);
  EXPECT_EQ(b.scanPointCount(), 1u);

  one.only_scan = "keel";
  const std::string msg = messageOf([&] { readExport(dir.file("export.xml"), one); });
  EXPECT_TRUE(contains(msg, "no scan named 'keel'")) << msg;
  EXPECT_TRUE(contains(msg, "bow, stern")) << msg;
}

TEST(LeicaExport, MissingSdbIsAnIoErrorNamingIt) {
  TempDir dir;
  writeHandMadeExport(dir);
  ::unlink(dir.file("stern.sdb").c_str());
  const std::string msg = messageOf([&] { readExport(dir.file("export.xml")); });
  EXPECT_TRUE(contains(msg, dir.file("export.xml"))) << msg;
  EXPECT_TRUE(contains(msg, "scan 'stern'")) << msg;
  EXPECT_TRUE(contains(msg, dir.file("stern.sdb"))) << msg;
  EXPECT_THROW(readExport(dir.file("export.xml")), IoError);
  EXPECT_THROW(readExport(dir.file("missing.xml")), IoError);
}

TEST(LeicaExport, SdbThatDoesNotFitNamesTheScan) {
  TempDir dir;
  writeHandMadeExport(dir);
  // The XML declares 3 points; give the file 2.
  std::string bow = hull_modelling::test::readText(dir.file("scans/sub/bow.sdb"));
  writeText(dir.file("scans/sub/bow.sdb"), bow.substr(0, bow.size() - 23));
  const std::string msg = messageOf([&] { readExport(dir.file("export.xml")); });
  EXPECT_TRUE(contains(msg, "scan 'bow'")) << msg;
  EXPECT_TRUE(contains(msg, "inconsistent")) << msg;
  EXPECT_THROW(readExport(dir.file("export.xml")), FormatError);
}

TEST(LeicaExport, MalformedXmlIsAFormatErrorWithLine) {
  const std::string bad = variant("</Survey>", "</Surve>");
  const std::string msg = messageOf([&] { parseExportXml(bad, "/tmp", "bad.xml"); });
  EXPECT_TRUE(contains(msg, "bad.xml:")) << msg;
  EXPECT_TRUE(contains(msg, "malformed XML")) << msg;
  EXPECT_THROW(parseExportXml(bad, "/tmp", "bad.xml"), FormatError);
  EXPECT_THROW(parseExportXml("", "/tmp"), FormatError);
  EXPECT_THROW(parseExportXml("<LandXML>", "/tmp"), FormatError);
  EXPECT_TRUE(contains(messageOf([] { parseExportXml("<html/>", "."); }), "not LandXML"));
}

TEST(LeicaExport, NanCoordinatesAreRejected) {
  const std::string cg = variant("1200010 2600020 413", "1200010 nan 413");
  const std::string msg = messageOf([&] { parseExportXml(cg, ".", "e.xml"); });
  EXPECT_TRUE(contains(msg, "e.xml:7:")) << msg;
  EXPECT_TRUE(contains(msg, "REF1")) << msg;
  EXPECT_TRUE(contains(msg, "not finite")) << msg;
  EXPECT_THROW(parseExportXml(cg, ".", "e.xml"), FormatError);

  const std::string grid = variant("e=\"2600001.5\"", "e=\"NaN\"");
  EXPECT_TRUE(contains(messageOf([&] { parseExportXml(grid, "."); }), "not finite"));
  const std::string inf = variant("instrumentHeight=\"1.625\"", "instrumentHeight=\"inf\"");
  EXPECT_TRUE(contains(messageOf([&] { parseExportXml(inf, "."); }), "not finite"));
}

TEST(LeicaExport, BadNumbersAndReferencesAreRejected) {
  auto fails = [](const std::string& xml, const std::string& expected) {
    const std::string msg = messageOf([&] { parseExportXml(xml, ".", "e.xml"); });
    EXPECT_TRUE(contains(msg, expected)) << "expected '" << expected << "', got: " << msg;
  };
  fails(variant("1200010 2600020 413", "1200010 2600020"), "expected 3 coordinates");
  fails(variant("hghthO=\"410.75\"", "hghthO=\"4l0\""), "'4l0' is not a number");
  fails(variant("hghthO=\"410.75\"", ""), "no attribute 'hghthO'");
  fails(variant("pntRef=\"STN1\"/>", "pntRef=\"STN9\"/>"), "'STN9'");
  fails(variant("panorama=\"TRUE\"", "panorama=\"maybe\""), "not true or false");
  fails(variant("numberOfPoints=\"3\"", "numberOfPoints=\"3.5\""), "not a point count");
  fails(variant("startTime=\"2024-05-01T10:30:00.5Z\"", "startTime=\"yesterday\""),
        "not an ISO 8601 time");
  fails(variant("<DocFileRef name=\"bow.sdb\" location=\"scans\\sub\"/>", ""), "no DocFileRef");
  fails(variant("name=\"bow.sdb\"", "name=\"bow\\\""), "is a folder, not a file");
  fails(variant("1200010 2600020 413", "1200010 2600021 413"), "twice with different coordinates");
}

TEST(LeicaExport, ToleratesMissingOptionalParts) {
  // No namespaces, no CgPoints, no times, station from stationName, no flag.
  const std::string xml = R"(<LandXML><Survey>
      <InstrumentSetup stationName="S"><Scan><DocFileRef name="a.sdb"/></Scan></InstrumentSetup>
      </Survey><HexagonLandXML><Point uniqueID="S"><Coordinates><Local>
      <Grid e="1" n="2" hghthO="3"/></Local></Coordinates></Point></HexagonLandXML></LandXML>)";
  const Export e = parseExportXml(xml, "/data", "e.xml");
  ASSERT_EQ(e.setups.size(), 1u);
  EXPECT_EQ(e.setups[0].id, "S");
  EXPECT_EQ(e.setups[0].station, Eigen::Vector3d(1, 2, 3));
  ASSERT_EQ(e.setups[0].scans.size(), 1u);
  const Scan& scan = e.setups[0].scans[0];
  EXPECT_EQ(scan.name, "a");
  EXPECT_EQ(scan.path, "/data/a.sdb");
  EXPECT_FALSE(scan.colour.has_value());
  EXPECT_FALSE(scan.declared_points.has_value());
  EXPECT_EQ(scan.start_time, 0.0);
}

TEST(LeicaExport, IsoTimes) {
  EXPECT_EQ(parseIsoTime("1970-01-01T00:00:00"), 0.0);
  EXPECT_EQ(parseIsoTime("2000-03-01"), 951868800.0);
  EXPECT_EQ(parseIsoTime(" 2024-02-29T23:59:59.25Z "), 1709251199.25);
  EXPECT_EQ(parseIsoTime("2024-05-01T12:30:00+02:00"), 1714559400.0);
  EXPECT_EQ(parseIsoTime("2024-05-01T08:30:00-0200"), 1714559400.0);
  EXPECT_EQ(parseIsoTime("1969-12-31T23:59:59"), -1.0);
  EXPECT_FALSE(parseIsoTime("2024-13-01"));
  EXPECT_FALSE(parseIsoTime("2024-05-01T25:00:00"));
  EXPECT_FALSE(parseIsoTime("2024-05-01T10:00:00 junk"));
  EXPECT_FALSE(parseIsoTime("noon"));
  EXPECT_EQ(formatIsoTime(1709251199.25), "2024-02-29T23:59:59.250Z");
  EXPECT_EQ(formatIsoTime(-1.0), "1969-12-31T23:59:59.000Z");
  EXPECT_EQ(parseIsoTime(formatIsoTime(1714559400.125)), 1714559400.125);
}

namespace {

// Two setups far from the grid origin, one scan of every layout.
Export sampleExport() {
  Export e;
  e.points.push_back({"S1", {2600000.123456789, 1200000.987654321, 412.5}, 1714558830.5, ""});
  e.points.push_back({"CP1", {2600100.5, 1200200.25, 400.0}, 0.0, "reference"});
  e.points.push_back({"M1", {2600050.75, 1200150.5, 401.0}, 1714558900.0, "measured"});
  const SdbLayout layouts[] = {SdbLayout::kHeader520Record20, SdbLayout::kHeader504Record20,
                               SdbLayout::kHeader520Record23Rgb, SdbLayout::kHeader520Record24Rgb};
  for (int s = 0; s < 2; ++s) {
    InstrumentSetup setup;
    setup.id = "setup" + std::to_string(s);
    setup.station_name = s == 0 ? "S1" : "";
    setup.station = s == 0 ? e.points[0].position : Eigen::Vector3d(2600020.5, 1200030.25, 411.0);
    setup.instrument_height = 1.5 + s * 0.125;
    for (int k = 0; k < 2; ++k) {
      Scan scan;
      scan.layout = layouts[2 * s + k];
      scan.name = "scan " + std::to_string(s) + "/" + std::to_string(k);
      scan.start_time = 1714560000.0 + 60 * (2 * s + k);
      if (s == 1) scan.file = "sdb/setup1_" + std::to_string(k) + ".sdb";
      const bool colour = sdbHasColour(scan.layout);
      for (int i = 0; i < 24 * 23; ++i) {  // a count that makes the colour sizes ambiguous
        scan.points.push_back(
            Eigen::Vector3f(0.1f * i, 20.f + 0.01f * i, -1.f - 0.001f * i), uint16_t(i),
            uint16_t(1000 - i), uint16_t(i % 24), uint16_t(i / 24),
            colour ? std::optional<Rgb>(Rgb{uint8_t(i), 2, uint8_t(255 - i)}) : std::nullopt);
      }
      setup.scans.push_back(std::move(scan));
    }
    e.setups.push_back(std::move(setup));
  }
  return e;
}

void expectSame(const Export& a, const Export& b) {
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].name, b.points[i].name);
    EXPECT_EQ(a.points[i].position, b.points[i].position);  // exact in double
    EXPECT_EQ(a.points[i].stamp, b.points[i].stamp);
    EXPECT_EQ(a.points[i].point_class, b.points[i].point_class);
  }
  ASSERT_EQ(a.setups.size(), b.setups.size());
  for (size_t s = 0; s < a.setups.size(); ++s) {
    const InstrumentSetup& x = a.setups[s];
    const InstrumentSetup& y = b.setups[s];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.station_name, y.station_name);
    EXPECT_EQ(x.station, y.station);
    EXPECT_EQ(x.instrument_height, y.instrument_height);
    ASSERT_EQ(x.scans.size(), y.scans.size());
    for (size_t k = 0; k < x.scans.size(); ++k) {
      SCOPED_TRACE(x.scans[k].name);
      EXPECT_EQ(x.scans[k].name, y.scans[k].name);
      EXPECT_EQ(x.scans[k].start_time, y.scans[k].start_time);
      EXPECT_EQ(x.scans[k].layout, y.scans[k].layout);
      EXPECT_EQ(x.scans[k].points.xyz, y.scans[k].points.xyz);
      EXPECT_EQ(x.scans[k].points.intensity, y.scans[k].points.intensity);
      EXPECT_EQ(x.scans[k].points.snr, y.scans[k].points.snr);
      EXPECT_EQ(x.scans[k].points.h_index, y.scans[k].points.h_index);
      EXPECT_EQ(x.scans[k].points.v_index, y.scans[k].points.v_index);
      EXPECT_EQ(x.scans[k].points.colors, y.scans[k].points.colors);
    }
  }
}

}  // namespace

TEST(LeicaExport, WriterRoundTrip) {
  TempDir dir;
  const Export e = sampleExport();
  writeExport(dir.file("out/export.xml"), e);
  EXPECT_TRUE(hull_modelling::test::fileExists(dir.file("out/scan_0_0.sdb")));
  EXPECT_TRUE(hull_modelling::test::fileExists(dir.file("out/sdb/setup1_1.sdb")));
  const Export back = readExport(dir.file("out/export.xml"));
  expectSame(e, back);
  EXPECT_EQ(back.setups[1].scans[0].file, "sdb/setup1_0.sdb");
  EXPECT_EQ(back.setups[0].scans[0].colour, std::optional<bool>(false));
  EXPECT_EQ(back.setups[1].scans[1].declared_points, std::optional<uint64_t>(24 * 23));
}

TEST(LeicaExport, WriterOptionsPanoramaFlagAndNoCounts) {
  TempDir dir;
  const Export e = sampleExport();
  WriteOptions options;
  options.colour_attribute = "panorama";
  options.write_point_counts = false;
  writeExport(dir.file("export.xml"), e, options);
  EXPECT_TRUE(
      contains(hull_modelling::test::readText(dir.file("export.xml")), "panorama=\"true\""));
  // 552 colour points of 23 bytes are as long as 529 of 24 bytes: without a
  // count, the colour scans are ambiguous.
  const std::string msg = messageOf([&] { readExport(dir.file("export.xml")); });
  EXPECT_TRUE(contains(msg, "ambiguous")) << msg;
  // With one point fewer the sizes are no longer ambiguous and everything reads back.
  Export trimmed = sampleExport();
  for (InstrumentSetup& s : trimmed.setups) {
    for (Scan& scan : s.scans) {
      ScanPoints& p = scan.points;
      const size_t n = p.size() - 1;
      p.xyz.resize(n);
      p.intensity.resize(n);
      p.snr.resize(n);
      p.h_index.resize(n);
      p.v_index.resize(n);
      if (p.hasColour()) p.colors.resize(n);
    }
  }
  writeExport(dir.file("export.xml"), trimmed, options);
  expectSame(trimmed, readExport(dir.file("export.xml")));
}

TEST(LeicaExport, WriterRejectsBadScans) {
  TempDir dir;
  Export e = sampleExport();
  e.setups[0].scans[0].layout = SdbLayout::kHeader520Record23Rgb;  // points have no colour
  EXPECT_THROW(writeExport(dir.file("a.xml"), e), FormatError);
  EXPECT_FALSE(hull_modelling::test::fileExists(dir.file("a.xml")));
  Export twice = sampleExport();
  twice.setups[1].scans[1].file = twice.setups[1].scans[0].file;
  EXPECT_THROW(writeExport(dir.file("b.xml"), twice), FormatError);
}
