// Reads the XML of an export with tinyxml2. Element and attribute names are
// compared without their namespace prefix, so LandXML and HeXML elements are
// found whether or not the export declares prefixes.

#include <strings.h>
#include <tinyxml2.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>

#include "hull_modelling/common/error.h"
#include "hull_modelling/common/file_path.h"
#include "hull_modelling/leica/export.h"

namespace hull_modelling {
namespace leica {

using common::FormatError;
using tinyxml2::XMLAttribute;
using tinyxml2::XMLElement;

namespace {

const char* localName(const char* name) {
  const char* colon = std::strrchr(name, ':');
  return colon ? colon + 1 : name;
}

bool isElement(const XMLElement* e, const char* name) {
  return std::strcmp(localName(e->Name()), name) == 0;
}

const XMLElement* child(const XMLElement* e, const char* name) {
  for (const XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
    if (isElement(c, name)) return c;
  }
  return nullptr;
}

void findAll(const XMLElement* e, const char* name, std::vector<const XMLElement*>* out) {
  for (const XMLElement* c = e->FirstChildElement(); c; c = c->NextSiblingElement()) {
    if (isElement(c, name)) {
      out->push_back(c);
    } else {
      findAll(c, name, out);
    }
  }
}

/// The first attribute whose local name is one of `names` (case-insensitive).
const XMLAttribute* attribute(const XMLElement* e, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    for (const XMLAttribute* a = e->FirstAttribute(); a; a = a->Next()) {
      if (strcasecmp(localName(a->Name()), name) == 0) return a;
    }
  }
  return nullptr;
}

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

class Parser {
 public:
  Parser(std::string name, std::string folder)
      : name_(std::move(name)), folder_(std::move(folder)) {}

  Export parse(const std::string& text) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS) {
      throw FormatError(name_ + ":" + std::to_string(doc.ErrorLineNum()) +
                        ": malformed XML: " + doc.ErrorStr());
    }
    const XMLElement* root = doc.RootElement();
    if (root == nullptr) throw FormatError(name_ + ": malformed XML: no root element");
    if (!isElement(root, "LandXML") && !isElement(root, "HexagonLandXML")) {
      throw FormatError(where(root) + "root element is <" + std::string(root->Name()) +
                        ">, not LandXML or HexagonLandXML");
    }
    std::vector<const XMLElement*> cg_points, setups;
    findAll(root, "CgPoint", &cg_points);
    findAll(root, "InstrumentSetup", &setups);
    for (const XMLElement* e : cg_points) parseCgPoint(e);
    if (isElement(root, "HexagonLandXML")) {
      parseHexPoints(root);
    } else {
      std::vector<const XMLElement*> hexml;
      findAll(root, "HexagonLandXML", &hexml);
      for (const XMLElement* e : hexml) parseHexPoints(e);
    }
    for (const XMLElement* e : setups) parseSetup(e);
    return std::move(export_);
  }

 private:
  std::string where(const XMLElement* e) const {
    return name_ + ":" + std::to_string(e->GetLineNum()) + ": ";
  }

  double number(const XMLElement* e, const std::string& what, const std::string& text) const {
    std::string t = trim(text);
    if (!t.empty() && t[0] == '+') t.erase(0, 1);
    double v = 0.0;
    const auto result = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || result.ec != std::errc() || result.ptr != t.data() + t.size()) {
      throw FormatError(where(e) + what + ": '" + text + "' is not a number");
    }
    if (!std::isfinite(v)) throw FormatError(where(e) + what + ": '" + text + "' is not finite");
    return v;
  }

  double requiredNumber(const XMLElement* e, const char* name) const {
    const XMLAttribute* a = attribute(e, {name});
    if (a == nullptr) {
      throw FormatError(where(e) + "<" + e->Name() + "> has no attribute '" + name + "'");
    }
    return number(e, std::string("attribute ") + name, a->Value());
  }

  /// "north east height" text as (east, north, height).
  Eigen::Vector3d neh(const XMLElement* e, const std::string& what, const char* text) const {
    std::vector<std::string> tokens;
    std::string token;
    for (const char* c = text; *c; ++c) {
      if (std::isspace(static_cast<unsigned char>(*c))) {
        if (!token.empty()) tokens.push_back(token);
        token.clear();
      } else {
        token += *c;
      }
    }
    if (!token.empty()) tokens.push_back(token);
    if (tokens.size() != 3) {
      throw FormatError(where(e) + what + ": expected 3 coordinates (north east height), found " +
                        std::to_string(tokens.size()));
    }
    return Eigen::Vector3d(number(e, what + " east", tokens[1]),
                           number(e, what + " north", tokens[0]),
                           number(e, what + " height", tokens[2]));
  }

  double time(const XMLElement* e, std::initializer_list<const char*> names) const {
    const XMLAttribute* a = attribute(e, names);
    if (a == nullptr || trim(a->Value()).empty()) return 0.0;
    const std::optional<double> t = parseIsoTime(a->Value());
    if (!t) {
      throw FormatError(where(e) + "attribute " + a->Name() + ": '" + a->Value() +
                        "' is not an ISO 8601 time");
    }
    return *t;
  }

  void addPoint(const XMLElement* e, SurveyedPoint point) {
    const auto found = index_.find(point.name);
    if (found == index_.end()) {
      index_[point.name] = export_.points.size();
      export_.points.push_back(std::move(point));
      return;
    }
    SurveyedPoint& known = export_.points[found->second];
    if ((known.position - point.position).norm() > 1e-3) {
      throw FormatError(where(e) + "point '" + point.name +
                        "' appears twice with different coordinates");
    }
    if (known.point_class.empty()) known.point_class = point.point_class;
    if (known.stamp == 0.0) known.stamp = point.stamp;
  }

  void parseCgPoint(const XMLElement* e) {
    const XMLAttribute* name = attribute(e, {"name", "oID"});
    const char* text = e->GetText();
    const bool blank = text == nullptr || trim(text).empty();
    if (blank && attribute(e, {"pntRef"})) return;  // a reference to another point
    if (name == nullptr || trim(name->Value()).empty()) {
      throw FormatError(where(e) + "CgPoint has no name");
    }
    SurveyedPoint p;
    p.name = trim(name->Value());
    if (blank) throw FormatError(where(e) + "CgPoint '" + p.name + "' has no coordinates");
    p.position = neh(e, "CgPoint '" + p.name + "'", text);
    p.stamp = time(e, {"timeStamp", "time"});
    addPoint(e, std::move(p));
  }

  void parseHexPoints(const XMLElement* hexml) {
    std::vector<const XMLElement*> points;
    findAll(hexml, "Point", &points);
    for (const XMLElement* e : points) {
      const XMLElement* coordinates = child(e, "Coordinates");
      const XMLElement* local = coordinates ? child(coordinates, "Local") : nullptr;
      const XMLElement* grid = local ? child(local, "Grid") : nullptr;
      if (grid == nullptr) continue;  // no local grid coordinates (e.g. WGS84 only)
      const XMLAttribute* id = attribute(e, {"uniqueID", "name", "id"});
      if (id == nullptr || trim(id->Value()).empty()) {
        throw FormatError(where(e) + "HeXML Point has no uniqueID");
      }
      SurveyedPoint p;
      p.name = trim(id->Value());
      p.position = Eigen::Vector3d(requiredNumber(grid, "e"), requiredNumber(grid, "n"),
                                   requiredNumber(grid, "hghthO"));
      if (const XMLAttribute* c = attribute(e, {"class"})) p.point_class = trim(c->Value());
      p.stamp = time(e, {"timeStamp", "time"});
      addPoint(e, std::move(p));
    }
  }

  const SurveyedPoint& pointNamed(const XMLElement* e, const std::string& name) const {
    const auto found = index_.find(name);
    if (found == index_.end()) {
      throw FormatError(where(e) + "refers to point '" + name + "', which the export lacks");
    }
    return export_.points[found->second];
  }

  std::optional<bool> colourFlag(const XMLElement* e) const {
    const XMLAttribute* a = attribute(e, {"colour", "color", "panorama", "hasColour", "hasColor",
                                          "withColour", "withColor", "rgb"});
    if (a == nullptr) return std::nullopt;
    const std::string v = lower(trim(a->Value()));
    if (v == "true" || v == "1" || v == "yes") return true;
    if (v == "false" || v == "0" || v == "no") return false;
    throw FormatError(where(e) + "attribute " + a->Name() + ": '" + a->Value() +
                      "' is not true or false");
  }

  std::string resolve(const std::string& file) const {
    if (!file.empty() && file[0] == '/') return file;
    if (folder_.empty()) return file;
    return folder_ + "/" + file;
  }

  Scan parseScan(const XMLElement* e) const {
    Scan scan;
    std::vector<const XMLElement*> refs;
    findAll(e, "DocFileRef", &refs);
    if (refs.empty()) throw FormatError(where(e) + "Scan has no DocFileRef to its SDB file");
    const XMLElement* ref = refs.front();
    const XMLAttribute* file_name = attribute(ref, {"name", "fileName"});
    if (file_name == nullptr || trim(file_name->Value()).empty()) {
      throw FormatError(where(ref) + "DocFileRef has no file name");
    }
    std::string location;
    if (const XMLAttribute* l = attribute(ref, {"location"})) location = trim(l->Value());
    for (const char* scheme : {"file://"}) {
      if (location.rfind(scheme, 0) == 0) location.erase(0, std::strlen(scheme));
    }
    std::string name = trim(file_name->Value());
    for (std::string* s : {&location, &name}) {
      for (char& c : *s) c = c == '\\' ? '/' : c;
    }
    if (name.back() == '/') {
      throw FormatError(where(ref) + "DocFileRef name '" + name + "' is a folder, not a file");
    }
    while (location.size() > 1 && location.back() == '/') location.pop_back();
    scan.file = location.empty() || location == "." ? name : location + "/" + name;
    scan.path = resolve(scan.file);

    if (const XMLAttribute* a = attribute(e, {"name", "id"})) scan.name = trim(a->Value());
    if (scan.name.empty()) {
      const size_t slash = name.find_last_of('/');
      scan.name = name.substr(slash == std::string::npos ? 0 : slash + 1);
      const size_t dot = scan.name.find_last_of('.');
      if (dot != std::string::npos && dot > 0) scan.name.erase(dot);
    }
    scan.start_time = time(e, {"startTime", "startDateTime", "timeStamp", "time"});
    scan.colour = colourFlag(e);
    if (const XMLAttribute* a = attribute(e, {"numberOfPoints", "pointCount", "numPoints"})) {
      const double n = number(e, std::string("attribute ") + a->Name(), a->Value());
      if (n < 0 || n != std::floor(n) || n > 1e15) {
        throw FormatError(where(e) + "attribute " + a->Name() + ": '" + a->Value() +
                          "' is not a point count");
      }
      scan.declared_points = static_cast<uint64_t>(n);
    }
    if (scan.colour)
      scan.layout = *scan.colour ? SdbLayout::kHeader520Record23Rgb : SdbLayout::kHeader520Record20;
    return scan;
  }

  void parseSetup(const XMLElement* e) {
    InstrumentSetup setup;
    if (const XMLAttribute* a = attribute(e, {"id", "name"})) setup.id = trim(a->Value());
    if (const XMLAttribute* a = attribute(e, {"stationName"}))
      setup.station_name = trim(a->Value());
    if (const XMLAttribute* a = attribute(e, {"instrumentHeight"})) {
      setup.instrument_height = number(e, "attribute instrumentHeight", a->Value());
    }
    const XMLElement* point = child(e, "InstrumentPoint");
    const char* text = point ? point->GetText() : nullptr;
    const XMLAttribute* ref = point ? attribute(point, {"pntRef"}) : nullptr;
    if (text != nullptr && !trim(text).empty()) {
      setup.station = neh(point, "InstrumentPoint", text);
    } else if (ref != nullptr) {
      setup.station = pointNamed(point, trim(ref->Value())).position;
    } else if (!setup.station_name.empty()) {
      setup.station = pointNamed(e, setup.station_name).position;
    }
    if (setup.id.empty()) setup.id = setup.station_name;
    std::vector<const XMLElement*> scans;
    findAll(e, "Scan", &scans);
    for (const XMLElement* s : scans) setup.scans.push_back(parseScan(s));
    export_.setups.push_back(std::move(setup));
  }

  std::string name_;
  std::string folder_;
  Export export_;
  std::map<std::string, size_t> index_;
};

}  // namespace

Export parseExportXml(const std::string& text, const std::string& folder, const std::string& name) {
  return Parser(name, folder).parse(text);
}

Export readExport(const std::string& xml_path, const ReadOptions& options) {
  std::ifstream in(xml_path, std::ios::binary);
  if (!in) throw common::IoError(xml_path + ": cannot open: " + std::strerror(errno));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw common::IoError(xml_path + ": read failed");
  Export data = parseExportXml(text, common::parentFolder(xml_path), xml_path);
  if (!options.only_scan.empty() && data.findScan(options.only_scan).second == nullptr) {
    std::string names;
    for (const InstrumentSetup& setup : data.setups) {
      for (const Scan& scan : setup.scans) names += (names.empty() ? "" : ", ") + scan.name;
    }
    throw FormatError(xml_path + ": no scan named '" + options.only_scan +
                      "' (scans: " + (names.empty() ? "none" : names) + ")");
  }
  if (!options.load_points) return data;
  for (InstrumentSetup& setup : data.setups) {
    for (Scan& scan : setup.scans) {
      if (!options.only_scan.empty() && scan.name != options.only_scan) continue;
      const std::string what = xml_path + ": scan '" + scan.name + "': ";
      try {
        SdbFile sdb = readSdb(scan.path, scan.colour, scan.declared_points);
        scan.layout = sdb.layout;
        scan.points = std::move(sdb.points);
        scan.loaded = true;
      } catch (const common::IoError& e) {
        throw common::IoError(what + e.what());
      } catch (const FormatError& e) {
        throw FormatError(what + e.what());
      }
    }
  }
  return data;
}

}  // namespace leica
}  // namespace hull_modelling
