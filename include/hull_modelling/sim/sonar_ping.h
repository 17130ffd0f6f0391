#pragma once

// A simulated ping as the sonar module reads it (what a ProjectedSonarImage of
// it carries).

#include "hull_modelling/sim/sonar.h"
#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace sim {

inline sonar::Ping toSonarPing(const SonarPing& s, double stamp = 0.0) {
  sonar::Ping p;
  p.stamp = stamp;
  p.beam_directions = s.beam_directions;
  p.ranges = s.ranges;
  p.beam_count = s.beam_count;
  p.dtype = static_cast<uint32_t>(s.dtype);
  p.is_bigendian = s.is_bigendian;
  p.data = s.data;
  return p;
}

}  // namespace sim
}  // namespace hull_modelling
