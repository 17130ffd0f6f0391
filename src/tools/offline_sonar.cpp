#include "offline_sonar.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <variant>

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_msgs/TFMessage.h>

#include <hull_modelling/ProjectedSonarImage.h>

#include "hull_modelling/common/atomic_file.h"
#include "hull_modelling/common/json.h"
#include "hull_modelling/common/progress.h"
#include "hull_modelling/common/trajectory.h"
#include "hull_modelling/ros/sonar_conversions.h"
#include "hull_modelling/ros/sonar_parameters.h"

namespace hull_modelling {
namespace tools {

namespace {

// The bag's ProjectedSonarImage topics (ours or marine_acoustic_msgs': same md5).
std::vector<std::string> sonarTopics(rosbag::Bag& bag) {
  const std::string md5 = ros::message_traits::MD5Sum<hull_modelling::ProjectedSonarImage>::value();
  std::set<std::string> topics;
  for (const rosbag::ConnectionInfo* c : rosbag::View(bag).getConnections()) {
    if (c->md5sum == md5) topics.insert(c->topic);
  }
  return {topics.begin(), topics.end()};
}

}  // namespace

std::string sonarTopic(rosbag::Bag& bag, const std::string& given) {
  if (!given.empty()) return given;
  const std::vector<std::string> topics = sonarTopics(bag);
  if (topics.size() != 1) {
    std::string list;
    for (const std::string& t : topics) list += (list.empty() ? "" : ", ") + t;
    throw std::runtime_error(topics.empty() ? "the bag holds no ProjectedSonarImage topic"
                                            : "the bag holds several ProjectedSonarImage topics (" +
                                                  list + "): choose one with --sonar-topic");
  }
  return topics.front();
}

std::unique_ptr<tf2::BufferCore> bagTransforms(rosbag::Bag& bag,
                                               std::map<std::string, std::string>* parent) {
  rosbag::View all(bag);
  const double length = (all.getEndTime() - all.getBeginTime()).toSec();
  auto buffer = std::make_unique<tf2::BufferCore>(ros::Duration(std::max(10.0, length + 10.0)));
  for (const rosbag::MessageInstance& m :
       rosbag::View(bag, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static"}))) {
    const auto tf = m.instantiate<tf2_msgs::TFMessage>();
    if (!tf) continue;
    const bool is_static = m.getTopic() == "/tf_static";
    for (const geometry_msgs::TransformStamped& t : tf->transforms) {
      try {
        buffer->setTransform(t, "bag", is_static);
        if (parent != nullptr) (*parent)[t.child_frame_id] = t.header.frame_id;
      } catch (const std::exception&) {
        // A malformed transform: the lookups that need it fail and are counted.
      }
    }
  }
  return buffer;
}

void addSonarOptions(CLI::App& app, SonarOfflineOptions* o) {
  app.add_option("--sonar-topic", o->topic,
                 "sonar topic (ProjectedSonarImage; default: the bag's only one)");
  app.add_option("--world-frame", o->world_frame,
                 "frame of the map (default: the root of the sonar's tf tree; with --poses: "
                 "the poses' frame)");
  // The detector's and the map's, as the sonar_mapper node's parameters.
  for (const conversions::SonarParameter& p : conversions::sonarParameters(&o->mapper, &o->cfar)) {
    CLI::Option* option = std::visit(
        [&](auto* field) { return app.add_option(p.option(), *field, p.help); }, p.field);
    if (p.name == "cfar") option->check(CLI::IsMember({"ca", "so", "go", "os"}));
  }
}

int runSonar(const SonarOfflineOptions& options) {
  if (!std::filesystem::is_regular_file(options.bag)) {
    throw std::runtime_error("no bag file " + options.bag);
  }
  sonar::SonarMapperConfig config = options.mapper;
  config.detector.cfar.kind = sonar::parseCfarKind(options.cfar);
  sonar::SonarMapper mapper(config);  // validates the options
  std::filesystem::create_directories(options.out);
  rosbag::Bag bag(options.bag, rosbag::bagmode::Read);

  const std::string topic = sonarTopic(bag, options.topic);
  rosbag::View pings(bag, rosbag::TopicQuery(topic));
  if (pings.size() == 0) throw std::runtime_error("no message on " + topic);

  // The whole tf tree of the bag, kept for its whole length.
  std::map<std::string, std::string> parent;
  const std::unique_ptr<tf2::BufferCore> tf = bagTransforms(bag, &parent);
  tf2::BufferCore& buffer = *tf;

  std::optional<common::Trajectory> given;
  if (!options.poses.empty()) given = common::readTum(options.poses);
  std::string world = options.world_frame;
  common::ProgressReporter progress("sonar pings", pings.size(), options.quiet);
  std::string sonar_frame;
  for (const rosbag::MessageInstance& m : pings) {
    progress.increment();
    const auto msg = m.instantiate<hull_modelling::ProjectedSonarImage>();
    if (!msg) {
      mapper.skip(sonar::SkipReason::kMalformed);
      continue;
    }
    const sonar::Ping ping = conversions::pingFromMsg(*msg);
    if (sonar_frame.empty()) sonar_frame = ping.frame_id;
    Eigen::Isometry3d world_T_sonar;
    try {
      if (given) {
        // The frame of the poses: <prefix of the sonar frame>/base_link by default.
        const size_t slash = ping.frame_id.rfind('/');
        const std::string base = !options.base_frame.empty() ? options.base_frame
                                 : slash == std::string::npos
                                     ? std::string("base_link")
                                     : ping.frame_id.substr(0, slash) + "/base_link";
        const std::optional<common::StampedPose> pose = given->at(ping.stamp, 0.05);
        if (!pose) throw tf2::LookupException("no pose in " + options.poses);
        // The mount at the ping's stamp: a tilt unit or a pan head moves it.
        world_T_sonar = pose->transform() * tf2::transformToEigen(buffer.lookupTransform(
                                                base, ping.frame_id, msg->header.stamp));
      } else {
        if (world.empty()) {
          // The root of the sonar frame's tree.
          world = ping.frame_id;
          for (int k = 0; k < 64 && parent.count(world); ++k) world = parent[world];
        }
        world_T_sonar =
            tf2::transformToEigen(buffer.lookupTransform(world, ping.frame_id, msg->header.stamp));
      }
    } catch (const tf2::TransformException&) {
      mapper.skip(sonar::SkipReason::kNoPose);
      continue;
    }
    mapper.process(ping, world_T_sonar);
  }
  progress.finish();
  if (given && world.empty()) world = "the frame of " + options.poses;

  const sonar::InspectionMap& map = mapper.map();
  mapper.map().writeOctomap(options.out + "/inspection_map.bt");
  mapper.map().writeCloud(options.out + "/sonar_cloud.ply");
  common::JsonObject counts;
  for (size_t k = 0; k < sonar::kSkipReasons; ++k) {
    const auto reason = static_cast<sonar::SkipReason>(k);
    counts.add(sonar::skipReasonName(reason), static_cast<double>(mapper.skipped(reason)));
  }
  const common::JsonObject summary =
      common::JsonObject()
          .add("bag", options.bag)
          .add("topic", topic)
          .add("world_frame", world)
          .add("pings_used", static_cast<double>(mapper.pingsUsed()))
          .add("pings_skipped", counts)
          .add("returns", static_cast<double>(mapper.returns()))
          .add("occupied_voxels", static_cast<double>(map.occupiedCount()))
          .add("coverage_m2", map.coverageArea())
          .add("map_resolution", map.config().resolution)
          .add("map_min_points", map.config().minPoints());
  common::writeFileAtomically(
      options.out + "/sonar_summary.json",
      [&](std::ostream& out) { out << summary.dump() << "\n"; }, false);
  std::printf("%s; %zu voxels occupied, coverage %.2f m^2, in %s\n", mapper.summary().c_str(),
              map.occupiedCount(), map.coverageArea(), world.c_str());
  std::printf("wrote %s/inspection_map.bt, %s/sonar_cloud.ply, %s/sonar_summary.json\n",
              options.out.c_str(), options.out.c_str(), options.out.c_str());
  return mapper.pingsUsed() > 0 ? 0 : 1;
}

}  // namespace tools
}  // namespace hull_modelling
