<launch>
  <!-- The metric scale of mono_odometry from the forward-looking sonar: ~scale,
       ~scaled_odom, ~scaled_points. With mono:=true it starts mono_odometry too. -->
  <arg name="robot" default="auv" doc="robot name (frame prefix, default topics)"/>
  <arg name="sonar" default="/$(arg robot)/sonar/image" doc="sonar topic (hull_modelling/ProjectedSonarImage)"/>
  <arg name="camera_info" default="/$(arg robot)/camera/camera_info" doc="the camera's sensor_msgs/CameraInfo"/>
  <arg name="odometry" default="/mono_odometry" doc="namespace of the visual odometry's odom, features, new_map"/>
  <arg name="mono" default="true" doc="also start mono_odometry (launch/mono_odometry.launch)"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <include if="$(arg mono)" file="$(find hull_modelling)/launch/mono_odometry.launch">
    <arg name="robot" value="$(arg robot)"/>
    <arg name="use_sim_time" value="$(arg use_sim_time)"/>
  </include>
  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="sonar_camera_scale" name="sonar_camera_scale" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/sonar_camera_scale.yaml"/>
    <param name="robot" value="$(arg robot)"/>
    <remap from="sonar" to="$(arg sonar)"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
    <remap from="odom" to="$(arg odometry)/odom"/>
    <remap from="features" to="$(arg odometry)/features"/>
    <remap from="new_map" to="$(arg odometry)/new_map"/>
  </node>
</launch>
