<launch>
  <!-- The hull frame from the camera's sightings of the marker bundle: tf HULL -> ROBOT/odom. -->
  <arg name="robot" default="mav" doc="robot name (frame prefix ROBOT/odom)"/>
  <arg name="image" default="/$(arg robot)/camera/image_raw" doc="camera images (sensor_msgs/Image)"/>
  <arg name="camera_info" default="/$(arg robot)/camera/camera_info" doc="the camera's calibration"/>
  <arg name="world_frame" default="hull" doc="the frame the reference marker defines"/>
  <arg name="reference_id" default="0" doc="the reference marker's id"/>
  <arg name="reference_size" default="0.4" doc="the reference marker's black square, m"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="marker_frame" name="marker_frame" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/marker_frame.yaml"/>
    <param name="robot" value="$(arg robot)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="reference_id" value="$(arg reference_id)"/>
    <param name="reference_size" value="$(arg reference_size)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
  </node>
</launch>
