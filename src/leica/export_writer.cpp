// Writes exports in the form the reader expects: LandXML 1.2 with a HeXML block
// for the classes of the surveyed points.

#include <tinyxml2.h>

#include <charconv>
#include <filesystem>
#include <set>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/error.h"
#include "hull_modelling/leica/export.h"

namespace hull_modelling {
namespace leica {

using tinyxml2::XMLElement;

namespace {

// Shortest text that reads back as the same double.
std::string text(double v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, result.ptr);
}

std::string neh(const Eigen::Vector3d& p) {
  return text(p.y()) + " " + text(p.x()) + " " + text(p.z());
}

std::string safeFileName(const std::string& name) {
  std::string out = name.empty() ? "scan" : name;
  for (char& c : out) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    if (!ok) c = '_';
  }
  return out;
}

std::string scanFile(const Scan& scan) {
  return scan.file.empty() ? safeFileName(scan.name) + ".sdb" : scan.file;
}

}  // namespace

std::string exportXml(const Export& data, const WriteOptions& options) {
  tinyxml2::XMLDocument doc;
  doc.InsertEndChild(doc.NewDeclaration("xml version=\"1.0\" encoding=\"UTF-8\""));
  XMLElement* root = doc.NewElement("LandXML");
  doc.InsertEndChild(root);
  root->SetAttribute("xmlns", "http://www.landxml.org/schema/LandXML-1.2");
  root->SetAttribute("xmlns:hexml", "http://xml.hexagon.com/schema/HeXML-1.8");
  root->SetAttribute("version", "1.2");
  XMLElement* units = root->InsertNewChildElement("Units");
  XMLElement* metric = units->InsertNewChildElement("Metric");
  metric->SetAttribute("linearUnit", "meter");
  metric->SetAttribute("angularUnit", "radians");

  XMLElement* cg_points = root->InsertNewChildElement("CgPoints");
  for (const SurveyedPoint& p : data.points) {
    XMLElement* e = cg_points->InsertNewChildElement("CgPoint");
    e->SetAttribute("name", p.name.c_str());
    if (p.stamp != 0.0) e->SetAttribute("timeStamp", formatIsoTime(p.stamp).c_str());
    e->SetText(neh(p.position).c_str());
  }

  XMLElement* survey = root->InsertNewChildElement("Survey");
  for (const InstrumentSetup& setup : data.setups) {
    XMLElement* s = survey->InsertNewChildElement("InstrumentSetup");
    s->SetAttribute("id", setup.id.c_str());
    if (!setup.station_name.empty()) s->SetAttribute("stationName", setup.station_name.c_str());
    s->SetAttribute("instrumentHeight", text(setup.instrument_height).c_str());
    s->InsertNewChildElement("InstrumentPoint")->SetText(neh(setup.station).c_str());
    for (const Scan& scan : setup.scans) {
      XMLElement* e = s->InsertNewChildElement("Scan");
      e->SetAttribute("name", scan.name.c_str());
      if (scan.start_time != 0.0) {
        e->SetAttribute("startTime", formatIsoTime(scan.start_time).c_str());
      }
      if (!options.colour_attribute.empty()) {
        const bool colour = scan.colour.value_or(sdbHasColour(scan.layout));
        e->SetAttribute(options.colour_attribute.c_str(), colour ? "true" : "false");
      }
      if (options.write_point_counts) {
        e->SetAttribute("numberOfPoints", static_cast<int64_t>(scan.points.size()));
      }
      const std::string file = scanFile(scan);
      const size_t slash = file.find_last_of('/');
      XMLElement* ref = e->InsertNewChildElement("DocFileRef");
      ref->SetAttribute("name", file.substr(slash == std::string::npos ? 0 : slash + 1).c_str());
      ref->SetAttribute("location",
                        slash == std::string::npos ? "." : file.substr(0, slash).c_str());
    }
  }

  XMLElement* hexml = nullptr;
  for (const SurveyedPoint& p : data.points) {
    if (p.point_class.empty()) continue;
    if (hexml == nullptr) {
      hexml = root->InsertNewChildElement("hexml:HexagonLandXML");
      hexml->SetAttribute("version", "1.8");
    }
    XMLElement* e = hexml->InsertNewChildElement("hexml:Point");
    e->SetAttribute("uniqueID", p.name.c_str());
    e->SetAttribute("class", p.point_class.c_str());
    XMLElement* grid = e->InsertNewChildElement("hexml:Coordinates")
                           ->InsertNewChildElement("hexml:Local")
                           ->InsertNewChildElement("hexml:Grid");
    grid->SetAttribute("e", text(p.position.x()).c_str());
    grid->SetAttribute("n", text(p.position.y()).c_str());
    grid->SetAttribute("hghthO", text(p.position.z()).c_str());
  }

  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  return std::string(printer.CStr(), static_cast<size_t>(printer.CStrSize() - 1));
}

void writeExport(const std::string& xml_path, const Export& data, const WriteOptions& options) {
  const std::filesystem::path folder = std::filesystem::path(xml_path).parent_path();
  std::set<std::filesystem::path> written;
  for (const InstrumentSetup& setup : data.setups) {
    for (const Scan& scan : setup.scans) {
      const std::filesystem::path file(scanFile(scan));
      const std::filesystem::path path = file.is_absolute() ? file : folder / file;
      if (!written.insert(path.lexically_normal()).second) {
        throw common::FormatError(xml_path + ": two scans would write " + path.string());
      }
      std::error_code ec;
      if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
      if (ec) {
        throw common::IoError(path.parent_path().string() + ": cannot create: " + ec.message());
      }
      try {
        writeSdb(path.string(), scan.points, scan.layout);
      } catch (const common::FormatError& e) {
        throw common::FormatError(xml_path + ": scan '" + scan.name + "': " + e.what());
      }
    }
  }
  const std::string xml = exportXml(data, options);
  common::writeFileAtomically(
      xml_path, [&](std::ostream& out) { out << xml; }, false);
}

}  // namespace leica
}  // namespace hull_modelling
