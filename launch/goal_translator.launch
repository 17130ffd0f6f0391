<launch>
  <!-- Goals and paths given in the hull frame, republished in ROBOT/odom. -->
  <arg name="robot" default="mav" doc="robot name (frame prefix ROBOT/odom)"/>
  <arg name="hull_goal" default="/hull_goal" doc="goals in hull (geometry_msgs/PoseStamped)"/>
  <arg name="hull_path" default="/hull_path" doc="paths in hull (nav_msgs/Path)"/>
  <arg name="goal" default="/$(arg robot)/goal" doc="the goals in ROBOT/odom"/>
  <arg name="path" default="/$(arg robot)/path" doc="the paths in ROBOT/odom"/>

  <node pkg="hull_modelling" type="goal_translator" name="$(arg robot)_goal_translator" output="screen">
    <param name="robot" value="$(arg robot)"/>
    <remap from="hull_goal" to="$(arg hull_goal)"/>
    <remap from="hull_path" to="$(arg hull_path)"/>
    <remap from="goal" to="$(arg goal)"/>
    <remap from="path" to="$(arg path)"/>
  </node>
</launch>
