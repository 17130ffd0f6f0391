#pragma once

// Blueprint Subsea Oculus SimplePingResult messages (message id 35, version 1
// layout, as the liboculus test recordings hold them) read from a file of
// messages placed one after another, as sonar Pings.

#include <cstdint>
#include <string>
#include <vector>

#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace sonar {

struct OculusPing {
  uint32_t ping_id = 0;
  double range = 0.0;             ///< m, the commanded range
  double range_resolution = 0.0;  ///< m per bin
  double frequency = 0.0;         ///< Hz
  double sound_speed = 0.0;       ///< m/s, as used
  /// Beam directions from the bearing table, (0, -sin b, cos b); range bin r at
  /// r * range_resolution; uint8 or uint16 samples, little endian.
  Ping ping;
};

/// Every message of the file. Throws common::IoError when it cannot be read and
/// common::FormatError naming the offset of a message that is not a version-0/1
/// SimplePingResult or whose sizes disagree.
std::vector<OculusPing> readOculusPings(const std::string& path);

}  // namespace sonar
}  // namespace hull_modelling
