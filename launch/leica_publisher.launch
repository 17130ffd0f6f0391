<launch>
  <!-- Publishes a Leica total station export: clouds, grid mesh and surveyed point frames. -->
  <arg name="export" doc="the export's XML file"/>
  <arg name="scan" default="" doc="only this scan (empty: every scan)"/>
  <arg name="frame_id" default="leica"/>

  <node pkg="hull_modelling" type="leica_publisher" name="leica_publisher" output="screen">
    <rosparam command="load" file="$(find hull_modelling)/config/leica_publisher.yaml"/>
    <param name="export" value="$(arg export)"/>
    <param name="scan" value="$(arg scan)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
  </node>
</launch>
