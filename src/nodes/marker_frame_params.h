#pragma once

// The parameters of the marker_frame node (documented in config/marker_frame.yaml).

#include <stdexcept>
#include <string>

#include <ros/node_handle.h>
#include <xmlrpcpp/XmlRpcValue.h>

#include "hull_modelling/frames/marker_frame.h"

namespace hull_modelling {
namespace nodes {

struct MarkerFrameNodeConfig {
  frames::MarkerFrameConfig core;
  std::string world_frame = "hull";
  std::string odom_frame;    ///< default "<robot>/odom"
  std::string camera_frame;  ///< empty: the image's frame_id
  bool publish_tf = true;
  double publish_rate = 10.0;  ///< Hz, world_frame -> odom_frame on tf between sightings
  double tf_timeout = 0.1;     ///< s to wait for odom_frame <- camera at an image's stamp
  double status_period = 1.0;  ///< s (wall) between /diagnostics messages
  double warning_period = 5.0;
};

namespace detail {

inline double number(const XmlRpc::XmlRpcValue& v, const std::string& what) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(v);
  throw std::invalid_argument(what + " must be a number");
}

inline Eigen::Vector3d triple(XmlRpc::XmlRpcValue& v, const std::string& what) {
  if (v.getType() != XmlRpc::XmlRpcValue::TypeArray || v.size() != 3) {
    throw std::invalid_argument(what + " must be a list of 3 numbers");
  }
  return {number(v[0], what), number(v[1], what), number(v[2], what)};
}

}  // namespace detail

/// Reads and checks the parameters; throws std::invalid_argument naming the first
/// that cannot work.
inline MarkerFrameNodeConfig readMarkerFrameConfig(const ros::NodeHandle& nh) {
  MarkerFrameNodeConfig c;
  std::string robot = "mav";
  nh.param("robot", robot, robot);
  nh.param("world_frame", c.world_frame, c.world_frame);
  nh.param("odom_frame", c.odom_frame, robot + "/odom");
  nh.param("camera_frame", c.camera_frame, c.camera_frame);
  nh.param("publish_tf", c.publish_tf, c.publish_tf);
  nh.param("publish_rate", c.publish_rate, c.publish_rate);
  nh.param("tf_timeout", c.tf_timeout, c.tf_timeout);
  nh.param("status_period", c.status_period, c.status_period);
  nh.param("warning_period", c.warning_period, c.warning_period);

  // The bundle: the reference marker defines world_frame; `markers` lists the
  // others with their poses relative to it.
  frames::MarkerSpec reference = c.core.bundle.markers.front();
  nh.param("reference_family", reference.family, reference.family);
  nh.param("reference_id", reference.id, reference.id);
  nh.param("reference_size", reference.size, reference.size);
  c.core.bundle.markers = {reference};
  XmlRpc::XmlRpcValue list;
  if (nh.getParam("markers", list)) {
    if (list.getType() != XmlRpc::XmlRpcValue::TypeArray) {
      throw std::invalid_argument("markers must be a list of {family, id, size, xyz, rpy}");
    }
    for (int i = 0; i < list.size(); ++i) {
      XmlRpc::XmlRpcValue& m = list[i];
      const std::string what = "markers[" + std::to_string(i) + "]";
      if (m.getType() != XmlRpc::XmlRpcValue::TypeStruct || !m.hasMember("id")) {
        throw std::invalid_argument(what + " needs at least an id");
      }
      frames::MarkerSpec s = reference;
      if (m.hasMember("family")) s.family = static_cast<std::string>(m["family"]);
      s.id = static_cast<int>(detail::number(m["id"], what + ".id"));
      if (m.hasMember("size")) s.size = detail::number(m["size"], what + ".size");
      const Eigen::Vector3d xyz =
          m.hasMember("xyz") ? detail::triple(m["xyz"], what + ".xyz") : Eigen::Vector3d::Zero();
      const Eigen::Vector3d rpy =
          m.hasMember("rpy") ? detail::triple(m["rpy"], what + ".rpy") : Eigen::Vector3d::Zero();
      s.hull_T_tag = frames::tagPoseFromXyzRpy(xyz, rpy);
      c.core.bundle.markers.push_back(s);
    }
  }

  frames::DetectorConfig& d = c.core.detector;
  nh.param("decimation", d.decimation, d.decimation);
  nh.param("blur", d.blur, d.blur);
  nh.param("refine_edges", d.refine_edges, d.refine_edges);
  nh.param("sharpening", d.sharpening, d.sharpening);
  nh.param("max_hamming", d.max_hamming, d.max_hamming);
  nh.param("threads", d.threads, d.threads);
  nh.param("min_decision_margin", d.min_decision_margin, d.min_decision_margin);
  nh.param("min_contrast", d.min_contrast, d.min_contrast);
  nh.param("corner_refinement", d.corner_refinement, d.corner_refinement);
  nh.param("gamma", d.gamma, d.gamma);

  frames::PoseConfig& p = c.core.pose;
  nh.param("max_reprojection_error", p.max_reprojection_error, p.max_reprojection_error);
  nh.param("max_ambiguity", p.max_ambiguity, p.max_ambiguity);
  nh.param("ambiguity_angle", p.ambiguity_angle, p.ambiguity_angle);
  nh.param("corner_sigma", p.corner_sigma, p.corner_sigma);
  nh.param("max_position_sigma", p.max_position_sigma, p.max_position_sigma);
  nh.param("min_side", p.min_side, p.min_side);
  nh.param("iterations", p.iterations, p.iterations);

  frames::AlignmentConfig& a = c.core.alignment;
  nh.param("drift_translation", a.drift_translation, a.drift_translation);
  nh.param("drift_rotation", a.drift_rotation, a.drift_rotation);
  nh.param("max_distance", a.max_distance, a.max_distance);
  nh.param("max_incidence", a.max_incidence, a.max_incidence);
  nh.param("gate_distance", a.gate_distance, a.gate_distance);
  nh.param("gate_angle", a.gate_angle, a.gate_angle);
  nh.param("restart_after", a.restart_after, a.restart_after);
  nh.param("time_jump", a.time_jump, a.time_jump);

  if (c.world_frame.empty() || c.odom_frame.empty() || c.world_frame == c.odom_frame) {
    throw std::invalid_argument("world_frame and odom_frame must be set and differ");
  }
  if (!(c.publish_rate >= 0 && c.tf_timeout >= 0 && c.status_period > 0)) {
    throw std::invalid_argument("need publish_rate >= 0, tf_timeout >= 0, status_period > 0");
  }
  const std::string problem = c.core.check();
  if (!problem.empty()) throw std::invalid_argument(problem);
  return c;
}

}  // namespace nodes
}  // namespace hull_modelling
