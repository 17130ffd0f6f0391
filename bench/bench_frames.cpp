// Marker detection and pose (frames::MarkerFramePipeline) on one core: median
// time per image with the reference marker in view, 1280x720 and 640x480 mono,
// views rendered by the simulator from 2, 4 and 8 m at 30 degrees.

#include <cstdio>
#include <vector>

#include "bench_support.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/frames/marker_frame.h"
#include "hull_modelling/sim/camera.h"
#include "hull_modelling/sim/ray_caster.h"
#include "hull_modelling/sim/world.h"

using namespace hull_modelling;

int main() {
  const sim::World world = sim::makeHullWorld();
  sim::RayCaster caster(world);
  caster.setState(world.earth_T_hull, world.water_level);
  const Eigen::Isometry3d earth_T_tag = world.earth_T_hull * world.marker.hull_T_tag;
  const Eigen::Vector3d centre = earth_T_tag.translation();
  const Eigen::Vector3d out = -earth_T_tag.linear().col(2);
  frames::MarkerFrameConfig config;
  config.bundle.markers = {frames::MarkerSpec{"tag36h11", world.marker.id, world.marker.size,
                                              frames::referenceTagPose()}};
  bool all_met = true;
  struct Size {
    int width, height;
    double focal, target_ms;
  };
  for (const Size& size : {Size{1280, 720, 1000.0, 15.0}, Size{640, 480, 500.0, 5.0}}) {
    sim::CameraConfig camera_config;
    camera_config.width = size.width;
    camera_config.height = size.height;
    camera_config.fx = camera_config.fy = size.focal;
    camera_config.cx = 0.5 * (size.width - 1);
    camera_config.cy = 0.5 * (size.height - 1);
    camera_config.threads = 2;
    const sim::CameraRenderer renderer(caster, camera_config);
    const frames::CameraModel camera = camera_config.model();
    std::vector<double> times;
    for (double distance : {2.0, 4.0, 8.0}) {
      const Eigen::Vector3d eye =
          centre + distance * (Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()) * out);
      const sim::CameraImage image = renderer.render(sim::opticalLookAt(eye, centre), 1);
      const frames::GrayImage gray{static_cast<int>(image.width), static_cast<int>(image.height),
                                   image.data};
      frames::MarkerFramePipeline pipeline(config);
      size_t found = 0;
      std::vector<double> here;
      const int repeats = 100;
      for (int i = 0; i < repeats; ++i) {
        const frames::ImageResult r = pipeline.processImage(0.0, gray, camera, nullptr);
        here.push_back(r.seconds);
        found += r.pose.markers > 0;
      }
      times.insert(times.end(), here.begin(), here.end());
      std::printf("%dx%d from %.0f m: marker found in %zu of %d runs, median %.2f ms\n", size.width,
                  size.height, distance, found, repeats, 1e3 * common::percentile(here, 0.5));
      if (found != static_cast<size_t>(repeats)) all_met = false;
    }
    const std::string name = std::to_string(size.width) + "x" + std::to_string(size.height);
    all_met &= bench::report("detect_and_pose_" + name + "_median",
                             1e3 * common::percentile(times, 0.5), "ms", size.target_ms, false);
    bench::info("detect_and_pose_" + name + "_p95", 1e3 * common::percentile(times, 0.95), "ms");
  }
  return all_met ? 0 : 1;
}
