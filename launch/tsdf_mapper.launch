<launch>
  <!-- TSDF mapping of the Ouster sweeps: ~mesh_markers and ~mesh in WORLD_FRAME, services
       ~generate_mesh, ~save_mesh, ~save_map, ~load_map, ~reset. -->
  <arg name="robot" default="mav" doc="robot name (frame prefix ROBOT/odom, ROBOT/base_link)"/>
  <arg name="points" default="/ouster/points" doc="sweep topic (sensor_msgs/PointCloud2)"/>
  <arg name="world_frame" default="hull"
       doc="map frame: hull (needs hull -> ROBOT/odom on tf) or ROBOT/odom"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="tsdf_mapper" name="tsdf_mapper" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/tsdf_mapper.yaml"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="robot" value="$(arg robot)"/>
    <remap from="points" to="$(arg points)"/>
  </node>
</launch>
