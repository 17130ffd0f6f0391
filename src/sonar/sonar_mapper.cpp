#include "hull_modelling/sonar/sonar_mapper.h"

#include <sstream>

#include "hull_modelling/common/error.h"

namespace hull_modelling {
namespace sonar {

const char* skipReasonName(SkipReason reason) {
  switch (reason) {
    case SkipReason::kMalformed:
      return "malformed";
    case SkipReason::kNoPose:
      return "no pose";
    case SkipReason::kBusy:
      return "busy";
  }
  return "?";
}

SonarMapper::SonarMapper(const SonarMapperConfig& config)
    : detector_(config.detector), map_(config.map) {}

PingResult SonarMapper::process(const Ping& ping, const Eigen::Isometry3d& world_T_sonar) {
  PingResult result;
  std::vector<BeamReturn> returns;
  try {
    if (!world_T_sonar.matrix().allFinite()) throw common::FormatError("the pose is not finite");
    returns = detector_.detect(ping, &result.detection, &scratch_);
  } catch (const common::FormatError& e) {
    skip(SkipReason::kMalformed);
    result.error = e.what();
    return result;
  }
  const Eigen::Isometry3f t = world_T_sonar.cast<float>();
  result.points.reserve(returns.size());
  for (const BeamReturn& r : returns) result.points.push_back(t * r.point);
  result.new_voxels = map_.add(result.points);
  result.used = true;
  ++used_;
  returns_ += returns.size();
  return result;
}

std::string SonarMapper::summary() const {
  size_t skipped = 0;
  for (size_t n : skipped_) skipped += n;
  std::ostringstream s;
  s << used_ << " pings used, " << skipped << " skipped";
  if (skipped > 0) {
    s << " (";
    bool first = true;
    for (size_t k = 0; k < kSkipReasons; ++k) {
      if (skipped_[k] == 0) continue;
      s << (first ? "" : ", ") << skipped_[k] << " " << skipReasonName(static_cast<SkipReason>(k));
      first = false;
    }
    s << ")";
  }
  return s.str();
}

void SonarMapper::reset() {
  map_.reset();
  used_ = returns_ = 0;
  skipped_.fill(0);
}

}  // namespace sonar
}  // namespace hull_modelling
