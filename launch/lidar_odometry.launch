<launch>
  <!-- LiDAR-only edge odometry on the Ouster sweeps: ~odom and the tf ROBOT/odom -> ROBOT/base_link. -->
  <arg name="robot" default="mav" doc="frame prefix: ROBOT/odom, ROBOT/base_link"/>
  <arg name="points" default="/ouster/points" doc="sweep topic (sensor_msgs/PointCloud2)"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="lidar_odometry" name="lidar_odometry" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/lidar_odometry.yaml"/>
    <param name="robot" value="$(arg robot)"/>
    <remap from="points" to="$(arg points)"/>
  </node>
</launch>
