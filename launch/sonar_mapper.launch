<launch>
  <!-- The acoustic inspection map of the forward-looking sonar: ~map_markers, ~cloud and
       ~coverage in WORLD_FRAME, services ~save_map and ~reset. -->
  <arg name="robot" default="auv" doc="robot name (frame prefix ROBOT/odom, default sonar topic)"/>
  <arg name="sonar" default="/$(arg robot)/sonar/image"
       doc="sonar topic (hull_modelling/ProjectedSonarImage, as marine_acoustic_msgs)"/>
  <arg name="world_frame" default="hull"
       doc="map frame: hull (needs hull -> ROBOT/odom on tf; until then the map is made in ROBOT/odom) or ROBOT/odom"/>
  <arg name="map_resolution" default="0.1" doc="m, voxel edge of the inspection map"/>
  <arg name="colour_by" default="depth" doc="colour of the voxels in ~map_markers: depth or hits"/>
  <arg name="save_directory" default="" doc="folder ~save_map writes to when the request names none"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="sonar_mapper" name="sonar_mapper" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/sonar_mapper.yaml"/>
    <param name="robot" value="$(arg robot)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="map_resolution" value="$(arg map_resolution)"/>
    <param name="colour_by" value="$(arg colour_by)"/>
    <param name="save_directory" value="$(arg save_directory)"/>
    <remap from="sonar" to="$(arg sonar)"/>
  </node>
</launch>
