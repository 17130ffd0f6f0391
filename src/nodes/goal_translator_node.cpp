// goal_translator: goals and paths given in the shared frame (hull, or any frame
// on tf) republished in this robot's odometry frame with the current alignment
// (frames::hullToOdom). `hull_goal` (geometry_msgs/PoseStamped) -> `goal`,
// `hull_path` (nav_msgs/Path) -> `path`, both in odom_frame. A goal or path
// that cannot be translated (no alignment on tf yet) is refused with an error,
// never sent untranslated; refusals are counted on ~refused (std_msgs/UInt32).

#include <string>

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <std_msgs/UInt32.h>
#include <tf2_eigen/tf2_eigen.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>

#include "hull_modelling/frames/alignment.h"

using namespace hull_modelling;

namespace {

class GoalTranslator {
 public:
  GoalTranslator(ros::NodeHandle nh, ros::NodeHandle pnh) : listener_(buffer_) {
    std::string robot = "mav";
    pnh.param("robot", robot, robot);
    pnh.param("odom_frame", odom_frame_, robot + "/odom");
    pnh.param("tf_timeout", tf_timeout_, tf_timeout_);
    goal_pub_ = nh.advertise<geometry_msgs::PoseStamped>("goal", 10);
    path_pub_ = nh.advertise<nav_msgs::Path>("path", 10, true);
    refused_pub_ = pnh.advertise<std_msgs::UInt32>("refused", 10, true);
    goal_sub_ = nh.subscribe("hull_goal", 10, &GoalTranslator::goal, this);
    path_sub_ = nh.subscribe("hull_path", 10, &GoalTranslator::path, this);
    ROS_INFO("goal_translator: %s and %s -> %s in %s", goal_sub_.getTopic().c_str(),
             path_sub_.getTopic().c_str(), goal_pub_.getTopic().c_str(), odom_frame_.c_str());
  }

 private:
  void refuse() {
    std_msgs::UInt32 n;
    n.data = ++refused_;
    refused_pub_.publish(n);
  }

  // frame_T_odom (the alignment, for frame = hull), latest; false when unknown.
  bool alignment(const std::string& frame, Eigen::Isometry3d* frame_T_odom) {
    std::string error;
    if (frame.empty() || !buffer_.canTransform(frame, odom_frame_, ros::Time(0),
                                               ros::Duration(tf_timeout_), &error)) {
      refuse();
      ROS_ERROR(
          "goal_translator: refused a goal in '%s': no transform to %s yet (%s); nothing "
          "sent",
          frame.c_str(), odom_frame_.c_str(), error.c_str());
      return false;
    }
    *frame_T_odom =
        tf2::transformToEigen(buffer_.lookupTransform(frame, odom_frame_, ros::Time(0)));
    return true;
  }

  geometry_msgs::Pose translate(const Eigen::Isometry3d& frame_T_odom,
                                const geometry_msgs::Pose& pose) {
    Eigen::Isometry3d p;
    tf2::fromMsg(pose, p);
    return tf2::toMsg(frames::hullToOdom(frame_T_odom, p));
  }

  void goal(const geometry_msgs::PoseStamped::ConstPtr& msg) {
    Eigen::Isometry3d frame_T_odom;
    if (!alignment(msg->header.frame_id, &frame_T_odom)) return;
    geometry_msgs::PoseStamped out;
    out.header.stamp = msg->header.stamp;
    out.header.frame_id = odom_frame_;
    out.pose = translate(frame_T_odom, msg->pose);
    goal_pub_.publish(out);
  }

  void path(const nav_msgs::Path::ConstPtr& msg) {
    Eigen::Isometry3d frame_T_odom;
    if (!alignment(msg->header.frame_id, &frame_T_odom)) return;
    nav_msgs::Path out;
    out.header.stamp = msg->header.stamp;
    out.header.frame_id = odom_frame_;
    for (const geometry_msgs::PoseStamped& p : msg->poses) {
      if (!p.header.frame_id.empty() && p.header.frame_id != msg->header.frame_id) {
        refuse();
        ROS_ERROR("goal_translator: refused a path whose waypoints are in '%s', not '%s'",
                  p.header.frame_id.c_str(), msg->header.frame_id.c_str());
        return;
      }
      geometry_msgs::PoseStamped q;
      q.header.stamp = p.header.stamp;
      q.header.frame_id = odom_frame_;
      q.pose = translate(frame_T_odom, p.pose);
      out.poses.push_back(q);
    }
    path_pub_.publish(out);
  }

  std::string odom_frame_;
  double tf_timeout_ = 0.1;
  tf2_ros::Buffer buffer_;
  tf2_ros::TransformListener listener_;
  ros::Publisher goal_pub_, path_pub_, refused_pub_;
  ros::Subscriber goal_sub_, path_sub_;
  uint32_t refused_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "goal_translator");
  GoalTranslator node{ros::NodeHandle(), ros::NodeHandle("~")};
  ros::spin();
  return 0;
}
