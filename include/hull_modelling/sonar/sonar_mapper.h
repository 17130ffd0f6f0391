#pragma once

// The sonar mapping pipeline that the sonar_mapper node and offline_model both
// drive: each ping with the sonar's pose in the world frame is turned into
// returns (PingDetector), placed in the world and added to the inspection map;
// pings that cannot be used are counted by the reason.

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hull_modelling/sonar/detector.h"
#include "hull_modelling/sonar/inspection_map.h"
#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace sonar {

struct SonarMapperConfig {
  DetectorConfig detector;
  InspectionMapConfig map;
};

/// Why a ping was not used.
enum class SkipReason {
  kMalformed,  ///< sizes, dtype, beam directions or ranges (validatePing)
  kNoPose,     ///< no world <- sonar at its stamp
  kBusy,       ///< arrived while another was being processed
};
constexpr size_t kSkipReasons = 3;
/// "malformed", "no pose", "busy".
const char* skipReasonName(SkipReason reason);

struct PingResult {
  bool used = false;
  std::string error;  ///< why it was skipped (malformed), else empty
  DetectionStats detection;
  std::vector<Eigen::Vector3f> points;  ///< the returns in the world frame
  size_t new_voxels = 0;
};

class SonarMapper {
 public:
  /// Throws std::invalid_argument for a bad config.
  explicit SonarMapper(const SonarMapperConfig& config = SonarMapperConfig());

  /// Detects the ping's returns, places them with world_T_sonar and adds them to
  /// the map. A malformed ping is counted and reported, never thrown.
  PingResult process(const Ping& ping, const Eigen::Isometry3d& world_T_sonar);
  /// Counts a ping the caller could not give to process().
  void skip(SkipReason reason) { ++skipped_[static_cast<size_t>(reason)]; }

  const InspectionMap& map() const { return map_; }
  const PingDetector& detector() const { return detector_; }
  size_t pingsUsed() const { return used_; }
  size_t skipped(SkipReason reason) const { return skipped_[static_cast<size_t>(reason)]; }
  size_t returns() const { return returns_; }
  /// "120 pings used, 3 skipped (2 malformed, 1 no pose)".
  std::string summary() const;

  /// Empties the map and the counters.
  void reset();

 private:
  PingDetector detector_;
  DetectorScratch scratch_;
  InspectionMap map_;
  size_t used_ = 0, returns_ = 0;
  std::array<size_t, kSkipReasons> skipped_{};
};

}  // namespace sonar
}  // namespace hull_modelling
