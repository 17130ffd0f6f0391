<launch>
  <!-- Monocular visual odometry of the AUV's camera, up to scale: ~odom, ~features
       (x y z u v), ~new_map, service ~reset. -->
  <arg name="robot" default="auv" doc="robot name (frame prefix ROBOT/vo_odom, default camera topics)"/>
  <arg name="image" default="/$(arg robot)/camera/image_raw" doc="camera images (sensor_msgs/Image)"/>
  <arg name="camera_info" default="/$(arg robot)/camera/camera_info" doc="its sensor_msgs/CameraInfo"/>
  <arg name="publish_tf" default="false" doc="also ROBOT/vo_odom -> the camera frame on tf"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="mono_odometry" name="mono_odometry" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/mono_odometry.yaml"/>
    <param name="robot" value="$(arg robot)"/>
    <param name="publish_tf" value="$(arg publish_tf)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
  </node>
</launch>
