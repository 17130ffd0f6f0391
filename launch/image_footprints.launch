<launch>
  <!-- The camera images placed on the hull and its inspection coverage: ~footprints,
       ~coverage and ~covered_share in WORLD_FRAME, service ~save. -->
  <arg name="robot" default="mav" doc="robot name (default camera and defect report topics)"/>
  <arg name="image" default="/$(arg robot)/camera/image_raw" doc="camera images (sensor_msgs/Image)"/>
  <arg name="camera_info" default="/$(arg robot)/camera/camera_info" doc="its sensor_msgs/CameraInfo"/>
  <arg name="defect_reports" default="/$(arg robot)/defect_reports"
       doc="hull_modelling/DefectReport messages naming images by their stamp"/>
  <arg name="mesh" default="/tsdf_mapper/mesh" doc="hull mesh (shape_msgs/Mesh in WORLD_FRAME)"/>
  <arg name="mesh_file" default="" doc="PLY of the hull in WORLD_FRAME instead of the mesh topic"/>
  <arg name="points" default="/ouster/points"
       doc="LiDAR sweeps (sensor_msgs/PointCloud2), the depth of the images until a mesh comes"/>
  <arg name="world_frame" default="hull" doc="frame of the footprints and the mesh"/>
  <arg name="save_directory" default="" doc="folder ~save writes to when the request names none"/>
  <arg name="use_sim_time" default="false" doc="true when replaying a bag with --clock"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="hull_modelling" type="image_footprints" name="image_footprints" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/image_footprints.yaml"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="mesh_file" value="$(arg mesh_file)"/>
    <param name="save_directory" value="$(arg save_directory)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="camera_info" to="$(arg camera_info)"/>
    <remap from="defect_reports" to="$(arg defect_reports)"/>
    <remap from="mesh" to="$(arg mesh)"/>
    <remap from="points" to="$(arg points)"/>
  </node>
</launch>
