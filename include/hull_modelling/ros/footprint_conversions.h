#pragma once

// Image footprints and inspection coverage as rviz markers.

#include <string>

#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>

#include "hull_modelling/common/point_cloud.h"
#include "hull_modelling/frames/coverage.h"
#include "hull_modelling/frames/footprints.h"

namespace hull_modelling {
namespace conversions {

/// Appends the markers of a footprint, all with id `f.sequence`, in `frame`:
/// ns "hits", a SPHERE of diameter `size` at the hit, yellow, red when a
/// report marks a defect; ns "outlines", the outline as a closed LINE_STRIP
/// (corners that met nothing left out) in the same colour; ns "labels", a
/// TEXT_VIEW_FACING "label score" (score to two decimals) of height `size`
/// beside the hit for a defect, else a DELETE of it.
void appendFootprintMarkers(const frames::Footprint& f, const std::string& frame, double size,
                            visualization_msgs::MarkerArray* markers);

/// The coverage as a TRIANGLE_LIST marker (ns "coverage") in `frame`: each
/// triangle of `mesh` with its own colour (frames::coverageMesh: grey unseen,
/// viridis by the number of images). Throws common::FormatError as toMarker().
visualization_msgs::Marker coverageMarker(const common::TriangleMesh& mesh,
                                          const frames::CoverageResult& result,
                                          const std::string& frame);

}  // namespace conversions
}  // namespace hull_modelling
