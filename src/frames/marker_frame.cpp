#include "hull_modelling/frames/marker_frame.h"

#include <stdexcept>

#include "hull_modelling/common/timing.h"

namespace hull_modelling {
namespace frames {

namespace {

DetectorConfig withBundleFamilies(DetectorConfig detector, const MarkerBundle& bundle) {
  detector.families = bundle.families();
  return detector;
}

const MarkerFrameConfig& checked(const MarkerFrameConfig& config) {
  const std::string problem = config.check();
  if (!problem.empty()) throw std::invalid_argument("marker_frame: " + problem);
  return config;
}

}  // namespace

std::string MarkerFrameConfig::check() const {
  std::string p = bundle.check();
  if (p.empty()) p = withBundleFamilies(detector, bundle).check();
  if (p.empty()) p = pose.check();
  if (p.empty()) p = alignment.check();
  return p;
}

MarkerFramePipeline::MarkerFramePipeline(const MarkerFrameConfig& config)
    : config_(checked(config)),
      detector_(withBundleFamilies(config.detector, config.bundle)),
      filter_(config.alignment) {
  config_.detector = detector_.config();
}

ImageResult MarkerFramePipeline::processImage(double stamp, const GrayImage& image,
                                              const CameraModel& camera,
                                              const Eigen::Isometry3d* odom_T_camera) {
  if (camera.width != 0 && (static_cast<uint32_t>(image.width) != camera.width ||
                            static_cast<uint32_t>(image.height) != camera.height)) {
    throw std::invalid_argument("image of " + std::to_string(image.width) + "x" +
                                std::to_string(image.height) + " but the camera is " +
                                std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  ImageResult r;
  common::Stopwatch watch;
  r.detections = detector_.detect(image);
  r.pose = estimateBundlePose(r.detections, camera, config_.bundle, config_.pose);
  r.seconds = watch.seconds();
  ++counters_.images;
  if (r.pose.markers > 0) ++counters_.with_bundle;
  if (r.pose.valid) {
    ++counters_.poses;
  } else if (r.pose.markers > 0) {
    ++counters_.rejected_poses;
  }
  if (r.pose.valid && odom_T_camera) {
    r.sighting = true;
    r.verdict = filter_.add(Sighting{stamp, *odom_T_camera, r.pose});
    using V = AlignmentFilter::Verdict;
    if (r.verdict == V::kAccepted || r.verdict == V::kRestarted) {
      ++counters_.accepted;
      if (r.verdict == V::kRestarted) ++counters_.restarts;
    } else {
      ++counters_.rejected_sightings;
    }
  }
  return r;
}

}  // namespace frames
}  // namespace hull_modelling
