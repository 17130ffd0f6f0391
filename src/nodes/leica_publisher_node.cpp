// leica_publisher: publishes a Leica total station export for rviz and the
// other nodes. Each scan and the merged cloud go out as latched PointCloud2 in
// frame `leica` (fields x y z intensity rgb snr h_index v_index), the surveyed
// points as static tf frames leica/<name>, and the grid mesh as a latched
// Marker TRIANGLE_LIST. Points are relative to the frame origin (the first
// setup's origin), which is logged, stored as ~frame_origin and, when
// ~grid_frame is set, published as the static transform grid_frame -> leica.

#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <visualization_msgs/Marker.h>

#include "hull_modelling/leica/conversion.h"
#include "hull_modelling/leica/export.h"
#include "hull_modelling/ros/point_cloud_conversions.h"

using namespace hull_modelling;

namespace {

struct LeicaPublisherConfig {
  std::string export_path;           ///< the export's XML file (required)
  std::string scan;                  ///< publish only this scan; empty: all
  std::string frame_id = "leica";    ///< frame of the clouds, the mesh and the points
  std::string point_prefix;          ///< surveyed point frames; empty: "<frame_id>/"
  std::string grid_frame;            ///< when set, grid_frame -> frame_id is published
  bool publish_scans = true;         ///< one cloud per scan on scans/<name>
  bool publish_merged = true;        ///< all scans on `cloud`
  bool publish_mesh = true;          ///< the grid mesh on `mesh`
  bool use_scan_time = false;        ///< stamp with the scan start time instead of now
  int mesh_max_triangles = 2000000;  ///< larger meshes are thinned for rviz
  leica::GridMeshConfig mesh;
};

LeicaPublisherConfig readConfig(const ros::NodeHandle& nh) {
  LeicaPublisherConfig c;
  nh.param("export", c.export_path, c.export_path);
  nh.param("scan", c.scan, c.scan);
  nh.param("frame_id", c.frame_id, c.frame_id);
  nh.param("point_prefix", c.point_prefix, c.point_prefix);
  nh.param("grid_frame", c.grid_frame, c.grid_frame);
  nh.param("publish_scans", c.publish_scans, c.publish_scans);
  nh.param("publish_merged", c.publish_merged, c.publish_merged);
  nh.param("publish_mesh", c.publish_mesh, c.publish_mesh);
  nh.param("use_scan_time", c.use_scan_time, c.use_scan_time);
  nh.param("mesh_max_triangles", c.mesh_max_triangles, c.mesh_max_triangles);
  nh.param("mesh_max_range_step", c.mesh.max_range_step, c.mesh.max_range_step);
  nh.param("mesh_max_range_step_ratio", c.mesh.max_range_step_ratio, c.mesh.max_range_step_ratio);
  if (c.point_prefix.empty()) c.point_prefix = c.frame_id + "/";
  return c;
}

/// A name usable in tf frames and topics: letters, digits and '_' only.
std::string rosName(const std::string& name) {
  std::string out = name;
  for (char& ch : out) {
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  }
  if (out.empty() || !std::isalpha(static_cast<unsigned char>(out[0]))) out = "p" + out;
  return out;
}

geometry_msgs::TransformStamped staticTransform(const std::string& parent, const std::string& child,
                                                const Eigen::Vector3d& t, const ros::Time& stamp) {
  geometry_msgs::TransformStamped msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = parent;
  msg.child_frame_id = child;
  msg.transform.translation.x = t.x();
  msg.transform.translation.y = t.y();
  msg.transform.translation.z = t.z();
  msg.transform.rotation.w = 1.0;
  return msg;
}

visualization_msgs::Marker meshMarker(const common::TriangleMesh& mesh,
                                      const LeicaPublisherConfig& config, const ros::Time& stamp) {
  visualization_msgs::Marker m;
  m.header.frame_id = config.frame_id;
  m.header.stamp = stamp;
  m.ns = "leica_grid_mesh";
  m.id = 0;
  m.type = visualization_msgs::Marker::TRIANGLE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = m.scale.y = m.scale.z = 1.0;
  m.color.r = m.color.g = m.color.b = 0.8f;
  m.color.a = 1.0f;
  const size_t limit = static_cast<size_t>(std::max(1, config.mesh_max_triangles));
  const size_t stride = (mesh.triangles.size() + limit - 1) / limit;
  const bool coloured = !mesh.vertices.colors.empty();
  for (size_t t = 0; t < mesh.triangles.size(); t += std::max<size_t>(1, stride)) {
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.triangles[t][k];
      geometry_msgs::Point p;
      p.x = mesh.vertices.points[i].x();
      p.y = mesh.vertices.points[i].y();
      p.z = mesh.vertices.points[i].z();
      m.points.push_back(p);
      if (coloured) {
        std_msgs::ColorRGBA c;
        c.r = mesh.vertices.colors[i].r / 255.f;
        c.g = mesh.vertices.colors[i].g / 255.f;
        c.b = mesh.vertices.colors[i].b / 255.f;
        c.a = 1.f;
        m.colors.push_back(c);
      }
    }
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "leica_publisher");
  ros::NodeHandle nh;
  ros::NodeHandle pnh("~");
  const LeicaPublisherConfig config = readConfig(pnh);
  if (config.export_path.empty()) {
    ROS_FATAL("leica_publisher: parameter ~export (the export's XML file) is not set");
    return 1;
  }

  leica::Export data;
  try {
    leica::ReadOptions read;
    read.only_scan = config.scan;
    data = leica::readExport(config.export_path, read);
  } catch (const std::exception& e) {
    ROS_FATAL("leica_publisher: %s", e.what());
    return 1;
  }
  const Eigen::Vector3d origin = data.defaultOrigin();
  pnh.setParam("frame_origin", std::vector<double>{origin.x(), origin.y(), origin.z()});
  ROS_INFO(
      "leica_publisher: %zu scans, %zu points, %zu surveyed points from %s; frame '%s' "
      "origin (east north height) %.4f %.4f %.4f",
      data.scanCount(), data.scanPointCount(), data.points.size(), config.export_path.c_str(),
      config.frame_id.c_str(), origin.x(), origin.y(), origin.z());

  const ros::Time now = ros::Time::now();
  auto stampOf = [&](double scan_time) {
    return config.use_scan_time && scan_time > 0.0 ? ros::Time(scan_time) : now;
  };

  // Static frames: the surveyed points and, optionally, the grid offset.
  tf2_ros::StaticTransformBroadcaster static_tf;
  std::vector<geometry_msgs::TransformStamped> frames;
  if (!config.grid_frame.empty()) {
    frames.push_back(staticTransform(config.grid_frame, config.frame_id, origin, now));
  }
  for (const leica::SurveyedPoint& p : data.points) {
    frames.push_back(staticTransform(config.frame_id, config.point_prefix + rosName(p.name),
                                     p.position - origin, now));
  }
  if (!frames.empty()) static_tf.sendTransform(frames);

  std::vector<ros::Publisher> publishers;
  common::TriangleMesh mesh;
  for (const leica::InstrumentSetup& setup : data.setups) {
    for (const leica::Scan& scan : setup.scans) {
      if (!scan.loaded) continue;
      if (config.publish_scans) {
        common::PointCloud cloud = leica::toPointCloud(scan.points, setup.origin(), origin);
        cloud.frame_id = config.frame_id;
        sensor_msgs::PointCloud2 msg = conversions::toMsg(cloud);
        msg.header.stamp = stampOf(scan.start_time);
        publishers.push_back(
            nh.advertise<sensor_msgs::PointCloud2>("scans/" + rosName(scan.name), 1, true));
        publishers.back().publish(msg);
      }
      if (config.publish_mesh) {
        leica::appendMesh(&mesh, leica::gridMesh(scan.points, setup.origin(), origin, config.mesh));
      }
    }
  }
  if (config.publish_merged) {
    common::PointCloud merged = leica::mergedCloud(data, origin);
    merged.frame_id = config.frame_id;
    sensor_msgs::PointCloud2 msg = conversions::toMsg(merged);
    msg.header.stamp = stampOf(merged.stamp);
    publishers.push_back(nh.advertise<sensor_msgs::PointCloud2>("cloud", 1, true));
    publishers.back().publish(msg);
  }
  if (config.publish_mesh) {
    if (static_cast<int64_t>(mesh.triangles.size()) > config.mesh_max_triangles) {
      ROS_WARN("leica_publisher: the grid mesh has %zu triangles; publishing about %d for rviz",
               mesh.triangles.size(), config.mesh_max_triangles);
    }
    publishers.push_back(nh.advertise<visualization_msgs::Marker>("mesh", 1, true));
    publishers.back().publish(meshMarker(mesh, config, now));
  }
  ROS_INFO("leica_publisher: published; the topics are latched");
  ros::spin();
  return 0;
}
