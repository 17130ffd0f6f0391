#pragma once

#include <hull_modelling/ProjectedSonarImage.h>

#include "hull_modelling/sonar/ping.h"

namespace hull_modelling {
namespace conversions {

/// The ping of a ProjectedSonarImage (stamp, frame, beam directions, range
/// table and samples as given); sonar::validatePing checks it.
sonar::Ping pingFromMsg(const hull_modelling::ProjectedSonarImage& msg);

}  // namespace conversions
}  // namespace hull_modelling
