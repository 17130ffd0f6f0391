<?xml version="1.0"?>
<package format="2">
  <name>hull_modelling</name>
  <version>0.1.0</version>
  <description>
    3-D models of ship hulls and storage tanks from inspection robots: LiDAR-only
    edge odometry and TSDF mapping above water, a sonar inspection map and
    sonar-scaled monocular SLAM under water, Leica total station ground truth,
    and one marker-anchored hull frame shared by every robot.
  </description>
  <maintainer email="hull-modelling@example.com">hull_modelling developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>tf2_eigen</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>shape_msgs</depend>
  <depend>std_srvs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>eigen</depend>
  <depend>embree</depend>
  <depend>apriltag</depend>
  <depend>octomap</depend>
  <depend>cli11</depend>
  <depend>tinyxml2</depend>
  <depend>ceres-solver</depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
</package>
