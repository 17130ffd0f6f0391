#include "offline_footprints.h"

#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <variant>

#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include "hull_modelling/DefectReport.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/ros/footprint_parameters.h"
#include "hull_modelling/ros/image_conversions.h"

namespace hull_modelling {
namespace tools {

void addFootprintOptions(CLI::App& app, FootprintOfflineOptions* o) {
  app.add_flag("--footprints,!--no-footprints", o->enabled,
               "place the camera images on the mesh: OUT/footprints.json, OUT/footprints.csv, "
               "OUT/images/, OUT/coverage.ply, OUT/coverage.json");
  app.add_option("--defect-topic", o->defect_topic,
                 "hull_modelling/DefectReport messages (default /<robot>/defect_reports)");
  std::vector<conversions::CoreParameter> params = conversions::footprintParameters(&o->footprints);
  for (const conversions::CoreParameter& p : conversions::coverageParameters(&o->coverage)) {
    params.push_back(p);
  }
  for (const conversions::CoreParameter& p : params) {
    std::visit([&](auto* field) { app.add_option(p.option(), *field, "footprints: " + p.help); },
               p.field);
  }
}

bool runFootprints(rosbag::Bag& bag, const FootprintOfflineOptions& options,
                   const FootprintInputs& in) {
  if (in.mesh == nullptr || in.mesh->triangles.empty()) {
    std::printf("footprints: no mesh to place the images on: skipped\n");
    return false;
  }
  rosbag::View images(bag, rosbag::TopicQuery(in.image_topic));
  if (images.size() == 0) {
    std::printf("footprints: no images on %s: skipped\n", in.image_topic.c_str());
    return false;
  }
  const frames::CoverageMap map(*in.mesh, options.coverage);
  frames::FootprintPipeline pipeline(options.footprints);
  pipeline.setMesh(&map.rayQuery());
  std::filesystem::create_directories(in.out + "/images");

  std::optional<frames::CameraModel> camera;
  std::optional<Eigen::Isometry3d> base_T_camera;
  std::string camera_frame;
  size_t no_camera_info = 0, no_pose = 0, no_extrinsic = 0, unreadable = 0, saved = 0;
  size_t bad_reports = 0;
  // The images of the last report_window seconds, for a report that keeps one late.
  std::deque<std::pair<double, sensor_msgs::Image::ConstPtr>> recent;
  auto save = [&](const frames::Footprint& f, const sensor_msgs::Image& msg) {
    try {
      conversions::writePng(in.out + "/" + f.image_file, conversions::pngFromMsg(msg));
      ++saved;
    } catch (const std::invalid_argument& e) {
      if (++unreadable <= 3)
        std::fprintf(stderr, "offline_model: warning: image not saved: %s\n", e.what());
    }
  };
  const std::string defect_topic = options.defect_topic;
  rosbag::View messages(bag,
                        rosbag::TopicQuery({in.image_topic, in.camera_info_topic, defect_topic}));
  common::ProgressReporter progress("footprints", messages.size(), in.quiet);
  for (const rosbag::MessageInstance& m : messages) {
    progress.increment();
    if (m.getTopic() == in.camera_info_topic) {
      const auto info = m.instantiate<sensor_msgs::CameraInfo>();
      if (!info || camera) continue;
      try {
        camera = conversions::fromMsg(*info);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "offline_model: warning: camera_info ignored: %s\n", e.what());
      }
      continue;
    }
    if (m.getTopic() == defect_topic) {
      const auto report = m.instantiate<hull_modelling::DefectReport>();
      if (!report) {
        ++bad_reports;
        continue;
      }
      const frames::FootprintPipeline::Outcome o =
          pipeline.addReport({report->header.stamp.toSec(), report->score, report->label});
      if (o.kept && o.footprint->selected_by_report) {
        // Kept now: save its image if it is still at hand (and not saved yet).
        for (const auto& [stamp, msg] : recent) {
          if (stamp == o.footprint->stamp && msg &&
              !std::filesystem::exists(in.out + "/" + o.footprint->image_file)) {
            save(*o.footprint, *msg);
          }
        }
      }
      continue;
    }
    const auto msg = m.instantiate<sensor_msgs::Image>();
    if (!msg) continue;
    const double stamp = msg->header.stamp.toSec();
    recent.emplace_back(stamp, msg);
    while (!recent.empty() && recent.front().first < stamp - options.footprints.report_window - 1)
      recent.pop_front();
    if (!camera) {
      ++no_camera_info;
      continue;
    }
    if (!base_T_camera || msg->header.frame_id != camera_frame) {
      camera_frame = msg->header.frame_id;
      base_T_camera = in.extrinsic(camera_frame);
    }
    if (!base_T_camera) {
      ++no_extrinsic;
      continue;
    }
    const std::optional<common::StampedPose> pose = in.trajectory->at(stamp);
    if (!pose) {
      ++no_pose;
      continue;
    }
    frames::FootprintImage image;
    image.stamp = stamp;
    image.hull_T_camera = pose->transform() * *base_T_camera;
    image.camera = *camera;
    image.image_file = conversions::footprintImageName(msg->header.stamp);
    const frames::FootprintPipeline::Outcome o = pipeline.addImage(image);
    if (o.kept) save(*o.footprint, *msg);
  }
  progress.finish();

  const std::vector<frames::Footprint>& footprints = pipeline.footprints();
  frames::writeFootprintsCsv(in.out + "/footprints.csv", footprints);
  frames::writeFootprintsJson(in.out + "/footprints.json", footprints, pipeline.counters(),
                              in.frame);
  const frames::FootprintPipeline::Counters& c = pipeline.counters();
  const frames::ImageSelector::Counters& s = pipeline.selector().counters();
  size_t defects = 0;
  for (const frames::Footprint& f : footprints) defects += f.defect;
  std::printf(
      "footprints: %zu images, %zu placed on the mesh (%zu with a defect, %zu kept by a report), "
      "%zu images saved in %s/images; skipped: %zu before camera_info, %zu without a pose, %zu "
      "without the camera's extrinsic, %zu bad poses, %zu missing the mesh; %zu reports (%zu "
      "too late, %zu unmatched, %zu malformed)\n",
      c.images + no_camera_info + no_pose + no_extrinsic, c.footprints, defects,
      s.selected_by_report, saved, in.out.c_str(), no_camera_info, no_pose, no_extrinsic,
      c.skipped_bad_pose, c.skipped_mesh_missed, s.reports, s.reports_too_late, s.reports_unmatched,
      s.reports_invalid + bad_reports);
  if (!camera) {
    std::printf("footprints: no usable camera_info on %s: no coverage\n",
                in.camera_info_topic.c_str());
    return false;
  }
  const frames::CoverageResult r = map.compute(frames::coverageViews(footprints, *camera));
  frames::writeCoveragePly(in.out + "/coverage.ply", *in.mesh, r);
  frames::writeCoverageJson(in.out + "/coverage.json", r, options.coverage);
  std::printf(
      "coverage: %.1f %% of the mesh's %.0f m^2 covered at least once, %.1f %% at %.1f mm/px "
      "(%zu images, %.1f s) in %s/coverage.ply\n",
      100 * r.coveredShare(), r.total_area, 100 * r.resolvedShare(),
      options.coverage.required_resolution, r.views, r.seconds, in.out.c_str());
  return true;
}

}  // namespace tools
}  // namespace hull_modelling
