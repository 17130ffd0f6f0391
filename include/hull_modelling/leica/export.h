#pragma once

// The XML file of a Leica total station export (LandXML with Hexagon HeXML
// extensions): surveyed points, instrument setups and their scans, whose
// points live in SDB files referred to by the XML.
//
// Coordinates are global grid coordinates in metres, kept in double precision
// as east, north, height (x, y, z). Scan points are float32 relative to their
// setup origin; see toPointCloud() for bringing them into one frame.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "hull_modelling/leica/sdb.h"

namespace hull_modelling {
namespace leica {

/// A point surveyed by the station (LandXML CgPoint or HeXML Point).
struct SurveyedPoint {
  std::string name;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< east, north, height
  double stamp = 0.0;                                  ///< seconds since 1970 (UTC), 0 if unknown
  std::string point_class;  ///< HeXML class ("reference", "measured"), empty if none
};

struct Scan {
  std::string name;
  double start_time = 0.0;  ///< seconds since 1970 (UTC), 0 if unknown
  /// The XML's colour or panorama flag; nullopt when absent. The writer writes
  /// the flag of `layout` unless this is explicitly set.
  std::optional<bool> colour;
  std::optional<uint64_t> declared_points;  ///< point count stated by the XML, if any
  /// The SDB file as the XML refers to it (DocFileRef location/name), relative
  /// to the XML folder unless absolute. The writer uses "<scan name>.sdb" if empty.
  std::string file;
  std::string path;  ///< reader: `file` resolved against the XML folder
  SdbLayout layout = SdbLayout::kHeader520Record20;  ///< as read, or to write
  ScanPoints points;
  bool loaded = false;  ///< reader: whether `points` were read from the SDB
};

struct InstrumentSetup {
  std::string id;
  std::string station_name;
  Eigen::Vector3d station = Eigen::Vector3d::Zero();  ///< station point, east north height
  double instrument_height = 0.0;
  std::vector<Scan> scans;

  /// The origin of the scan points: the station raised by the instrument height.
  Eigen::Vector3d origin() const { return station + Eigen::Vector3d(0, 0, instrument_height); }
};

struct Export {
  std::vector<SurveyedPoint> points;
  std::vector<InstrumentSetup> setups;

  const SurveyedPoint* findPoint(const std::string& name) const;
  /// The first scan of that name and its setup, or nullptrs.
  std::pair<const InstrumentSetup*, const Scan*> findScan(const std::string& name) const;
  size_t scanCount() const;
  /// Points of the loaded scans.
  size_t scanPointCount() const;
  /// A frame offset for the float32 clouds: the first setup's origin, else the
  /// first surveyed point, else zero.
  Eigen::Vector3d defaultOrigin() const;
};

struct ReadOptions {
  bool load_points = true;  ///< false: parse the XML only (SDB paths are still resolved)
  std::string only_scan;    ///< when set, only this scan's SDB is read; FormatError if absent
};

/// Reads an export and the SDB files of its scans. Throws IoError when the XML
/// or an SDB file cannot be read, FormatError (naming the file, the line and the
/// reason) when the XML is malformed, not LandXML, a number is not a finite
/// number, a reference is unknown, or an SDB does not fit (see chooseSdbLayout).
Export readExport(const std::string& xml_path, const ReadOptions& options = {});

/// Parses XML text without reading any SDB; `folder` resolves the SDB paths and
/// `name` prefixes the errors. Throws FormatError.
Export parseExportXml(const std::string& text, const std::string& folder,
                      const std::string& name = "export");

struct WriteOptions {
  bool write_point_counts = true;           ///< write each scan's numberOfPoints
  std::string colour_attribute = "colour";  ///< "panorama" also works; "" writes no flag
};

/// The XML text of an export.
std::string exportXml(const Export& data, const WriteOptions& options = {});

/// Writes every scan's SDB file (folders created as needed) and then the XML,
/// each atomically. Throws IoError or FormatError (e.g. a scan whose colour does
/// not match its layout).
void writeExport(const std::string& xml_path, const Export& data, const WriteOptions& options = {});

/// Seconds since 1970 of an ISO 8601 time ("2024-05-01T10:20:30.25", optional
/// "Z" or "+hh:mm"; no zone means UTC); nullopt when it is not one.
std::optional<double> parseIsoTime(const std::string& text);
/// The ISO 8601 UTC form of a time, with milliseconds ("...T10:20:30.250Z").
std::string formatIsoTime(double seconds);

}  // namespace leica
}  // namespace hull_modelling
