#include "hull_modelling/ros/survey_writer.h"

#include <cstdio>
#include <filesystem>

#include <geometry_msgs/PoseStamped.h>
#include <hull_modelling/ProjectedSonarImage.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/json.h"
#include "hull_modelling/common/ply_io.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/common/timing.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/leica/export.h"
#include "hull_modelling/ros/point_cloud_conversions.h"

namespace hull_modelling {
namespace conversions {

using common::JsonObject;

hull_modelling::ProjectedSonarImage sonarPingMsg(const std::string& robot, double stamp,
                                                 const sim::SonarPing& ping) {
  hull_modelling::ProjectedSonarImage msg;
  msg.header.stamp.fromSec(stamp);
  msg.header.frame_id = robot + "/sonar";
  msg.ping_info.frequency = static_cast<float>(ping.frequency);
  msg.ping_info.sound_speed = static_cast<float>(ping.sound_speed);
  msg.ping_info.tx_beamwidths = ping.tx_beamwidths;
  msg.ping_info.rx_beamwidths = ping.rx_beamwidths;
  msg.beam_directions.resize(ping.beam_directions.size());
  for (size_t b = 0; b < ping.beam_directions.size(); ++b) {
    msg.beam_directions[b].x = ping.beam_directions[b].x();
    msg.beam_directions[b].y = ping.beam_directions[b].y();
    msg.beam_directions[b].z = ping.beam_directions[b].z();
  }
  msg.ranges = ping.ranges;
  msg.image.is_bigendian = ping.is_bigendian;
  msg.image.dtype = static_cast<uint32_t>(ping.dtype);
  msg.image.beam_count = ping.beam_count;
  msg.image.data = ping.data;
  return msg;
}

sensor_msgs::Image cameraImageMsg(const std::string& robot, double stamp,
                                  const sim::CameraImage& image) {
  sensor_msgs::Image msg;
  msg.header.stamp.fromSec(stamp);
  msg.header.frame_id = robot + "/camera_optical";
  msg.width = image.width;
  msg.height = image.height;
  msg.encoding = image.encoding;
  msg.step = image.step;
  msg.is_bigendian = 0;
  msg.data = image.data;
  return msg;
}

sensor_msgs::CameraInfo cameraInfo(const sim::CameraConfig& camera) {
  const sim::CameraIntrinsics in = camera.intrinsics();
  sensor_msgs::CameraInfo info;
  info.width = in.width;
  info.height = in.height;
  info.distortion_model = in.distortion_model;
  info.D = in.d;
  for (int i = 0; i < 9; ++i) info.K[i] = in.k[i];
  for (int i = 0; i < 9; ++i) info.R[i] = in.r[i];
  for (int i = 0; i < 12; ++i) info.P[i] = in.p[i];
  return info;
}

namespace {

geometry_msgs::Transform toTransform(const Eigen::Isometry3d& t) {
  geometry_msgs::Transform m;
  m.translation.x = t.translation().x();
  m.translation.y = t.translation().y();
  m.translation.z = t.translation().z();
  const Eigen::Quaterniond q(t.rotation());
  m.rotation.x = q.x();
  m.rotation.y = q.y();
  m.rotation.z = q.z();
  m.rotation.w = q.w();
  return m;
}

geometry_msgs::TransformStamped stampedTransform(double stamp, const std::string& parent,
                                                 const std::string& child,
                                                 const Eigen::Isometry3d& t) {
  geometry_msgs::TransformStamped m;
  m.header.stamp.fromSec(stamp);
  m.header.frame_id = parent;
  m.child_frame_id = child;
  m.transform = toTransform(t);
  return m;
}

JsonObject poseJson(const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.rotation());
  return JsonObject()
      .add("translation",
           std::vector<double>{t.translation().x(), t.translation().y(), t.translation().z()})
      .add("rotation_xyzw", std::vector<double>{q.x(), q.y(), q.z(), q.w()});
}

// Writes the survey into a bag and collects the trajectories for the TUM files.
class BagSink : public sim::SurveySink {
 public:
  explicit BagSink(rosbag::Bag* bag) : bag_(bag) {}

  void lidarSweep(const std::string&, const common::PointCloud& sweep) override {
    sensor_msgs::PointCloud2 msg;
    toMsg(sweep, &msg);
    bag_->write("/ouster/points", msg.header.stamp, msg);
    ++sweeps_;
  }

  void odometry(const std::string& robot, double stamp,
                const Eigen::Isometry3d& odom_T_base) override {
    const ros::Time t = writeTf(stamp, robot + "/odom", robot + "/base_link", odom_T_base);
    odom_.push_back(common::StampedPose::fromTransform(t.toSec(), odom_T_base));
  }

  void tiltUnit(const std::string& robot, double stamp,
                const Eigen::Isometry3d& base_T_tilt) override {
    writeTf(stamp, robot + "/base_link", robot + "/sonar_tilt", base_T_tilt);
  }

  void groundTruth(const std::string& robot, double stamp,
                   const Eigen::Isometry3d& hull_T_base) override {
    geometry_msgs::PoseStamped msg;
    msg.header.stamp.fromSec(stamp);
    msg.header.frame_id = "hull";
    const Eigen::Quaterniond q(hull_T_base.rotation());
    msg.pose.position.x = hull_T_base.translation().x();
    msg.pose.position.y = hull_T_base.translation().y();
    msg.pose.position.z = hull_T_base.translation().z();
    msg.pose.orientation.x = q.x();
    msg.pose.orientation.y = q.y();
    msg.pose.orientation.z = q.z();
    msg.pose.orientation.w = q.w();
    bag_->write("/" + robot + "/ground_truth/pose", msg.header.stamp, msg);
    truth_.push_back(common::StampedPose::fromTransform(msg.header.stamp.toSec(), hull_T_base));
  }

  void sonarPing(const std::string& robot, double stamp, const sim::SonarPing& ping) override {
    const hull_modelling::ProjectedSonarImage msg = sonarPingMsg(robot, stamp, ping);
    bag_->write("/" + robot + "/sonar/image", msg.header.stamp, msg);
    ++pings_;
  }

  void cameraImage(const std::string& robot, double stamp, const sim::CameraImage& image) override {
    const sensor_msgs::Image msg = cameraImageMsg(robot, stamp, image);
    bag_->write("/" + robot + "/camera/image_raw", msg.header.stamp, msg);
    sensor_msgs::CameraInfo info = camera_info_;
    info.header = msg.header;
    bag_->write("/" + robot + "/camera/camera_info", msg.header.stamp, info);
    ++images_;
  }

  sensor_msgs::CameraInfo camera_info_;
  size_t sweeps_ = 0;
  size_t pings_ = 0;
  size_t images_ = 0;
  common::Trajectory truth_, odom_;

 private:
  // One transform on /tf; its stamp as the bag has it.
  ros::Time writeTf(double stamp, const std::string& parent, const std::string& child,
                    const Eigen::Isometry3d& transform) {
    tf2_msgs::TFMessage msg;
    msg.transforms.push_back(stampedTransform(stamp, parent, child, transform));
    ros::Time t;
    t.fromSec(stamp);
    bag_->write("/tf", t, msg);
    return t;
  }

  rosbag::Bag* bag_;
};

JsonObject intrinsicsJson(const sim::CameraConfig& camera) {
  const sim::CameraIntrinsics in = camera.intrinsics();
  return JsonObject()
      .add("width", in.width)
      .add("height", in.height)
      .add("encoding", camera.encoding)
      .add("distortion_model", in.distortion_model)
      .add("D", in.d)
      .add("K", std::vector<double>(in.k.begin(), in.k.end()))
      .add("P", std::vector<double>(in.p.begin(), in.p.end()))
      .add("underwater", camera.underwater);
}

void writeStatic(rosbag::Bag* bag, double stamp,
                 const std::vector<geometry_msgs::TransformStamped>& transforms) {
  tf2_msgs::TFMessage msg;
  msg.transforms = transforms;
  auto header = boost::make_shared<std::map<std::string, std::string>>();
  // A connection header given to rosbag replaces its own: it must carry the type.
  (*header)["type"] = ros::message_traits::datatype<tf2_msgs::TFMessage>();
  (*header)["md5sum"] = ros::message_traits::md5sum<tf2_msgs::TFMessage>();
  (*header)["message_definition"] = ros::message_traits::definition<tf2_msgs::TFMessage>();
  (*header)["latching"] = "1";
  (*header)["callerid"] = "/simulate_survey";
  ros::Time t;
  t.fromSec(stamp);
  bag->write("/tf_static", t, msg, header);
}

JsonObject parametersJson(const sim::SurveyConfig& c) {
  JsonObject hull;
  hull.add("length", c.hull.length)
      .add("beam", c.hull.beam)
      .add("draught", c.hull.draught)
      .add("freeboard", c.hull.freeboard)
      .add("fullness", c.hull.fullness)
      .add("stations", c.hull.stations)
      .add("levels", c.hull.levels)
      .add("quay_gap", c.hull.quay_gap)
      .add("quay_height", c.hull.quay_height)
      .add("water_depth", c.hull.water_depth)
      .add("marker_id", c.hull.marker_id)
      .add("marker_size", c.hull.marker_size)
      .add("marker_x", c.hull.marker_x)
      .add("marker_height", c.hull.marker_height);
  JsonObject tank;
  tank.add("radius", c.tank.radius)
      .add("height", c.tank.height)
      .add("segments", c.tank.segments)
      .add("marker_id", c.tank.marker_id)
      .add("marker_size", c.tank.marker_size)
      .add("marker_azimuth", c.tank.marker_azimuth)
      .add("marker_height", c.tank.marker_height)
      .add("fill_level", c.tank.fill_level)
      .add("auv_fill_level", c.tank.auv_fill_level);
  JsonObject motion;
  motion.add("tide_amplitude", c.motion.tide_amplitude)
      .add("tide_period", c.motion.tide_period)
      .add("heave_amplitude", c.motion.heave_amplitude)
      .add("heave_period", c.motion.heave_period)
      .add("roll_amplitude", c.motion.roll_amplitude)
      .add("roll_period", c.motion.roll_period)
      .add("pitch_amplitude", c.motion.pitch_amplitude)
      .add("pitch_period", c.motion.pitch_period)
      .add("phase", c.motion.phase);
  JsonObject mission;
  mission.add("standoff", c.mission.standoff)
      .add("heights", c.mission.heights)
      .add("auv_standoff", c.mission.auv_standoff)
      .add("depths", c.mission.depths)
      .add("max_speed", c.mission.max_speed)
      .add("auv_max_speed", c.mission.auv_max_speed)
      .add("auv_tilt_to_shell", c.mission.auv_tilt_to_shell)
      .add("marker_look_distance", c.mission.marker_look_distance)
      .add("marker_look_angle", c.mission.marker_look_angle)
      .add("marker_look_rise", c.mission.marker_look_rise)
      .add("marker_look_hold", c.mission.marker_look_hold);
  JsonObject lidar;
  lidar.add("rows", c.lidar.rows)
      .add("columns", c.lidar.columns)
      .add("rate", c.lidar.rate)
      .add("vertical_fov", c.lidar.vertical_fov)
      .add("range_min", c.lidar.range_min)
      .add("range_max", c.lidar.range_max)
      .add("range_noise", c.lidar.range_noise)
      .add("range_noise_per_m", c.lidar.range_noise_per_m)
      .add("dropout", c.lidar.dropout)
      .add("max_incidence", c.lidar.max_incidence)
      .add("min_signal", c.lidar.min_signal);
  auto drift = [](const sim::DriftConfig& d) {
    return JsonObject()
        .add("translation_walk", d.translation_walk)
        .add("vertical_walk", d.vertical_walk)
        .add("yaw_walk", d.yaw_walk)
        .add("bias", std::vector<double>{d.bias.x(), d.bias.y(), d.bias.z()});
  };
  JsonObject out;
  out.add("world", c.world)
      .add("scenario", c.scenario)
      .add("duration", c.duration)
      .add("skip", c.skip)
      .add("seed", c.seed)
      .add("start_time", c.start_time)
      .add("hull", hull)
      .add("tank", tank)
      .add("vessel_motion", motion)
      .add("mission", mission)
      .add("lidar", lidar)
      .add("mav_drift", drift(c.mav.drift))
      .add("auv_drift", drift(c.auv.drift))
      .add("odometry_rate", c.mav.odometry_rate)
      .add("mav_camera_rate", c.mav_camera_rate)
      .add("auv_camera_rate", c.auv_camera_rate)
      .add("auv_camera_offset", c.auv_camera_offset)
      .add("sonar", JsonObject()
                        .add("beam_count", c.sonar.beam_count)
                        .add("horizontal_fov", c.sonar.horizontal_fov)
                        .add("vertical_aperture", c.sonar.vertical_aperture)
                        .add("range_min", c.sonar.range_min)
                        .add("range_max", c.sonar.range_max)
                        .add("range_bins", c.sonar.range_bins)
                        .add("rate", c.sonar.rate)
                        .add("frequency", c.sonar.frequency)
                        .add("sound_speed", c.sonar.sound_speed));
  return out;
}

void writeText(const std::string& path, const std::string& text) {
  common::writeFileAtomically(
      path, [&](std::ostream& o) { o << text << "\n"; }, false);
}

}  // namespace

namespace {

void writeGroundTruth(const sim::SurveyConfig& config, const sim::World& world,
                      const std::string& gt, const SurveyWriteOptions& options) {
  common::writePly(gt + "/mesh.ply", world.structure.mesh);
  common::writePly(gt + "/cloud.ply",
                   sim::sampleSurface(world.structure, options.cloud_spacing, config.seed));
  // Each robot's odometry frame is its start pose (see SurveySimulator).
  auto odomFrame = [&](const std::string& scenario) {
    sim::SurveyConfig c = config;
    c.scenario = scenario;
    return poseJson(sim::SurveySimulator(c).earthTOdom());
  };
  JsonObject mav, auv;
  mav.add("earth_T_odom", odomFrame("mav"))
      .add("base_link_T_os_sensor", poseJson(config.mav_T_lidar))
      .add("base_link_T_camera_optical", poseJson(config.mav_T_camera))
      .add("camera", intrinsicsJson(config.mav_camera));
  sim::SurveyConfig auv_config = config;
  auv_config.scenario = "auv";
  if (sim::makeWorld(auv_config).has_water) auv.add("earth_T_odom", odomFrame("auv"));
  // The tilt unit moves: base_link -> sonar_tilt is on /tf.
  auv.add("base_link_T_sonar_tilt_level", poseJson(config.auvTTilt(0.0)))
      .add("sonar_tilt_T_sonar", poseJson(config.tiltTSonar()))
      .add("sonar_tilt_T_camera_optical", poseJson(config.tiltTCamera()))
      .add("camera", intrinsicsJson(config.auv_camera));
  const Eigen::Vector3d& grid = config.leica.grid_origin;
  JsonObject extrinsics;
  extrinsics.add("hull_T_tag", poseJson(world.marker.hull_T_tag))
      .add("marker_id", world.marker.id)
      .add("marker_size", world.marker.size)
      .add("marker_family", world.marker.family)
      .add("earth_T_hull_at_rest", poseJson(world.earth_T_hull))
      .add("leica_grid_origin_of_earth", std::vector<double>{grid.x(), grid.y(), grid.z()})
      .add(config.mav.name, mav)
      .add(config.auv.name, auv);
  writeText(gt + "/extrinsics.json", extrinsics.dump());
  writeText(gt + "/parameters.json", parametersJson(config).dump());
}

SurveyWriteResult writeLeica(const sim::SurveyConfig& config, const std::string& out_dir,
                             const SurveyWriteOptions& options) {
  const sim::World world = sim::makeWorld(config);
  sim::RayCaster caster(world);
  const leica::Export survey = sim::simulateLeicaSurvey(caster, config.leica, config.seed);
  SurveyWriteResult result;
  result.export_path = out_dir + "/leica/survey.xml";
  leica::writeExport(result.export_path, survey);
  result.scan_points = survey.scanPointCount();
  const std::string gt = out_dir + "/ground_truth";
  std::filesystem::create_directories(gt);
  if (options.write_model) writeGroundTruth(config, world, gt, options);
  return result;
}

}  // namespace

SurveyWriteResult writeSurvey(const sim::SurveyConfig& config, const std::string& out_dir,
                              const SurveyWriteOptions& options) {
  if (config.scenario == "leica") return writeLeica(config, out_dir, options);
  sim::SurveySimulator sim(config);
  const sim::World& world = sim.world();
  const std::string gt = out_dir + "/ground_truth";
  std::filesystem::create_directories(gt);
  const std::string robot = config.scenario == "mav" ? config.mav.name : config.auv.name;

  SurveyWriteResult result;
  result.bag_path = out_dir + "/" + config.scenario + ".bag";
  const std::string tmp_path = result.bag_path + ".tmp";
  common::Trajectory truth, odom;
  {
    rosbag::Bag bag(tmp_path, rosbag::bagmode::Write);
    std::vector<geometry_msgs::TransformStamped> statics;
    const bool mav = config.scenario == "mav";
    if (mav) {
      statics.push_back(stampedTransform(config.start_time, robot + "/base_link",
                                         robot + "/os_sensor", config.mav_T_lidar));
      statics.push_back(stampedTransform(config.start_time, robot + "/base_link",
                                         robot + "/camera_optical", config.mav_T_camera));
    } else {
      // The sonar and the camera ride the tilt unit (base_link -> sonar_tilt on /tf).
      statics.push_back(stampedTransform(config.start_time, robot + "/sonar_tilt", robot + "/sonar",
                                         config.tiltTSonar()));
      statics.push_back(stampedTransform(config.start_time, robot + "/sonar_tilt",
                                         robot + "/camera_optical", config.tiltTCamera()));
    }
    writeStatic(&bag, config.start_time, statics);
    BagSink sink(&bag);
    sink.camera_info_ = cameraInfo(mav ? config.mav_camera : config.auv_camera);
    result.simulated_seconds = sim.endTime() - sim.startTime();
    common::ProgressReporter progress("simulating " + config.scenario + " (s)",
                                      static_cast<size_t>(std::ceil(result.simulated_seconds)),
                                      options.quiet);
    sim.run(sink, [&](double done, double) { progress.update(static_cast<size_t>(done)); });
    progress.finish();
    bag.close();
    result.sweeps = sink.sweeps_;
    result.pings = sink.pings_;
    result.images = sink.images_;
    result.poses = sink.truth_.size();
    truth = std::move(sink.truth_);
    odom = std::move(sink.odom_);
  }
  std::filesystem::rename(tmp_path, result.bag_path);
  common::writeTum(gt + "/" + robot + ".tum", truth);
  common::writeTum(gt + "/" + robot + "_odom.tum", odom);
  if (options.write_model) writeGroundTruth(config, world, gt, options);
  return result;
}

}  // namespace conversions
}  // namespace hull_modelling
