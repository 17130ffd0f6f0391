# leica_publisher: a Leica total station export (XML + SDB files) for rviz and tf.
# Defaults are those of LeicaPublisherConfig in src/nodes/leica_publisher_node.cpp.

export: ""              # the export's XML file (required; the launch file sets it)
scan: ""                # publish only the scan of this name; empty: every scan
frame_id: leica         # frame of the clouds, the mesh and the surveyed points
point_prefix: ""        # surveyed point frames are <point_prefix><name>; empty: "<frame_id>/"
grid_frame: ""          # when set, the static transform grid_frame -> frame_id (the
                        # frame origin in grid coordinates) is published
publish_scans: true     # each scan on scans/<name> (latched PointCloud2)
publish_merged: true    # every scan on cloud (latched PointCloud2)
publish_mesh: true      # the grid mesh on mesh (latched visualization_msgs/Marker)
use_scan_time: false    # stamp with the scan start time instead of the start of the node
mesh_max_triangles: 2000000    # larger meshes are thinned for rviz
mesh_max_range_step: 0.1       # m: grid neighbours are connected when their ranges differ
mesh_max_range_step_ratio: 0.05  # by at most step + ratio * (the smaller range)
