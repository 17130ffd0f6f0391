#include "offline_auv.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <variant>

#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2/exceptions.h>
#include <tf2_eigen/tf2_eigen.h>

#include <hull_modelling/ProjectedSonarImage.h>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/json.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/ros/image_conversions.h"
#include "hull_modelling/ros/mono_odometry_parameters.h"
#include "hull_modelling/ros/scale_parameters.h"
#include "hull_modelling/ros/sonar_conversions.h"

namespace hull_modelling {
namespace tools {

void addAuvOptions(CLI::App& app, AuvOfflineOptions* o) {
  std::vector<conversions::CoreParameter> params =
      conversions::monoOdometryParameters(&o->odometry);
  for (const conversions::CoreParameter& p :
       conversions::scaleParameters(&o->scale, &o->aperture_deg)) {
    params.push_back(p);
  }
  for (const conversions::CoreParameter& p : params) {
    std::visit([&](auto* field) { app.add_option(p.option(), *field, "auv: " + p.help); }, p.field);
  }
}

int runAuv(AuvOfflineOptions options) {
  const SonarOfflineOptions& so = options.sonar;
  if (!std::filesystem::is_regular_file(so.bag)) throw std::runtime_error("no bag file " + so.bag);
  options.scale.detector = so.mapper.detector;
  options.scale.detector.cfar.kind = sonar::parseCfarKind(so.cfar);
  options.scale.vertical_aperture = options.aperture_deg * M_PI / 180.0;
  options.scale.validate();
  options.odometry.validate();
  std::filesystem::create_directories(so.out);
  rosbag::Bag bag(so.bag, rosbag::bagmode::Read);
  const std::string sonar_topic = sonarTopic(bag, so.topic);

  // The camera: the first usable CameraInfo.
  std::optional<frames::CameraModel> camera;
  std::string camera_frame;
  std::string why = "no message";
  for (const rosbag::MessageInstance& m :
       rosbag::View(bag, rosbag::TopicQuery(options.camera_info_topic))) {
    const auto info = m.instantiate<sensor_msgs::CameraInfo>();
    if (!info) continue;
    try {
      camera = conversions::fromMsg(*info);
      camera_frame = info->header.frame_id;
      break;
    } catch (const std::exception& e) {
      why = e.what();
    }
  }
  if (!camera) {
    throw std::runtime_error("no usable camera_info on " + options.camera_info_topic + " (" + why +
                             "): give --camera-info-topic");
  }
  const std::unique_ptr<tf2::BufferCore> tf = bagTransforms(bag, nullptr);

  fusion::MonoOdometry odometry(*camera, options.odometry);
  std::unique_ptr<fusion::SonarCameraScale> scale;
  common::Trajectory visual, metric;
  std::ostringstream csv;
  csv << "# stamp,scale,standard_deviation,confidence_lower,confidence_upper,matches_used,"
         "matches_rejected,stale,map_id,ping_matches\n";
  size_t images = 0, tracked = 0, maps = 0, pings = 0, pings_used = 0, bad_images = 0,
         bad_pings = 0;
  std::vector<double> map_starts;
  std::string no_tf;
  rosbag::View view(bag,
                    rosbag::TopicQuery(std::vector<std::string>{options.image_topic, sonar_topic}));
  if (view.size() == 0) throw std::runtime_error("no message on " + options.image_topic);
  common::ProgressReporter progress("auv images and pings", view.size(), so.quiet);
  for (const rosbag::MessageInstance& m : view) {
    progress.increment();
    if (m.getTopic() == options.image_topic) {
      ++images;
      const auto msg = m.instantiate<sensor_msgs::Image>();
      frames::GrayImage gray;
      try {
        if (!msg) throw std::invalid_argument("not a sensor_msgs/Image");
        gray = conversions::grayFromMsg(*msg);
        if (camera_frame.empty()) camera_frame = msg->header.frame_id;
        const double stamp = msg->header.stamp.toSec();
        const fusion::MonoFrame frame = odometry.track(gray, stamp);
        if (frame.new_map) {
          ++maps;
          map_starts.push_back(stamp);
        }
        if (!frame.has_pose) continue;
        ++tracked;
        visual.push_back(common::StampedPose::fromTransform(stamp, frame.world_T_camera));
        if (!scale) continue;
        scale->addFrame(stamp, frame);
        if (const auto p = scale->metricPose()) {
          metric.push_back(common::StampedPose::fromTransform(stamp, *p));
        }
      } catch (const std::invalid_argument&) {
        ++bad_images;  // an unknown encoding, or an image of another size
      }
      continue;
    }
    ++pings;
    const auto msg = m.instantiate<hull_modelling::ProjectedSonarImage>();
    if (!msg) {
      ++bad_pings;
      continue;
    }
    if (!scale) {
      try {
        const Eigen::Isometry3d camera_T_sonar = tf2::transformToEigen(
            tf->lookupTransform(camera_frame, msg->header.frame_id, msg->header.stamp));
        scale = std::make_unique<fusion::SonarCameraScale>(*camera, camera_T_sonar, options.scale);
      } catch (const tf2::TransformException& e) {
        no_tf = e.what();
        continue;
      }
    }
    try {
      const fusion::ScaleUpdate up = scale->addPing(conversions::pingFromMsg(*msg));
      pings_used += up.used;
      const fusion::ScaleEstimate& e = up.estimate;
      if (!up.used || !e.valid) continue;
      char row[256];
      std::snprintf(row, sizeof row, "%.6f,%.6f,%.6f,%.6f,%.6f,%zu,%zu,%d,%u,%zu\n",
                    msg->header.stamp.toSec(), e.scale, e.stddev, e.lower, e.upper, e.used,
                    e.rejected, e.stale ? 1 : 0, scale->mapId(), up.matches);
      csv << row;
    } catch (const std::exception&) {
      ++bad_pings;  // malformed
    }
  }
  progress.finish();
  if (!scale) {
    throw std::runtime_error("no transform " + camera_frame + " <- the sonar in the bag's tf (" +
                             no_tf + ")");
  }

  const std::string out = so.out;
  common::writeTum(out + "/vo_trajectory.tum", visual);
  common::writeTum(out + "/metric_trajectory.tum", metric);
  common::writeFileAtomically(
      out + "/scale.csv", [&](std::ostream& o) { o << csv.str(); }, false);
  const fusion::ScaleEstimate& e = scale->estimate();
  const common::JsonObject summary = common::JsonObject()
                                         .add("bag", so.bag)
                                         .add("image_topic", options.image_topic)
                                         .add("sonar_topic", sonar_topic)
                                         .add("images", static_cast<double>(images))
                                         .add("images_tracked", static_cast<double>(tracked))
                                         .add("images_malformed", static_cast<double>(bad_images))
                                         .add("maps", static_cast<double>(maps))
                                         .add("map_starts", map_starts)
                                         .add("pings", static_cast<double>(pings))
                                         .add("pings_used", static_cast<double>(pings_used))
                                         .add("pings_malformed", static_cast<double>(bad_pings))
                                         .add("scale", e.valid ? e.scale : 0.0)
                                         .add("scale_standard_deviation", e.valid ? e.stddev : 0.0)
                                         .add("scale_stale", e.stale);
  common::writeFileAtomically(
      out + "/auv_summary.json", [&](std::ostream& o) { o << summary.dump() << "\n"; }, false);
  std::printf(
      "visual odometry: %zu of %zu images tracked, %zu map(s); scale: %zu of %zu pings used, "
      "last %s\n",
      tracked, images, maps, pings_used, pings,
      e.valid ? (std::to_string(e.scale) + " m per unit").c_str() : "none");
  std::printf(
      "wrote %s/vo_trajectory.tum, %s/metric_trajectory.tum, %s/scale.csv, %s/auv_summary.json\n",
      out.c_str(), out.c_str(), out.c_str(), out.c_str());
  const int sonar_status = runSonar(so);
  return tracked > 0 && e.valid ? sonar_status : 1;
}

}  // namespace tools
}  // namespace hull_modelling
