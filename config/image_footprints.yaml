# image_footprints: the camera images placed on the hull and the hull's inspection
# coverage. Defaults are those of FootprintConfig and CoverageConfig
# (include/hull_modelling/frames/footprints.h, coverage.h) and of the node
# (src/nodes/image_footprints_node.cpp). The footprint and coverage parameters
# are offline_model's options too (--select-every for select_every, ...). The
# camera pose world_frame <- the image's frame comes from tf at each image's stamp.

# --- frames and inputs
world_frame: hull        # frame of the footprints, the mesh and the markers: `hull` moves with
                         # the vessel; needs hull -> <robot>/odom on tf (marker alignment)
mesh_file: ""            # PLY of the hull in world_frame; empty: the shape_msgs/Mesh on `mesh`
                         # (the tsdf_mapper's ~mesh), and LiDAR sweeps on `points` until one comes
tf_timeout: 0.1          # s to wait for the pose at an image's (or a sweep's) stamp; an image
                         # without one is skipped and counted
max_sweep_age: 0.5       # s; without a mesh, an image takes its depth from the sweep closest in
                         # time within this (each point placed with tf at its own time)

# --- selection (FootprintConfig)
select_every: 10         # keep one image in every N (1: all), and every image a DefectReport names
report_window: 2.0       # s; an image not kept waits this long for a defect report, and a report
                         # for its image
stamp_tolerance: 0.001   # s; a report names the image stamped within it

# --- footprints (FootprintConfig)
footprint_max_range: 100.0   # m; a centre ray meets the hull within it
lidar_axis_angle: 0.035      # rad; LiDAR points this near the optical axis give the depth
lidar_min_points: 3          # LiDAR points near the axis a depth needs
lidar_inlier_distance: 0.03  # m; LiDAR points this near the plane fitted (robustly) to those
                             # round the axis are its inliers; the axis meets that plane, or
                             # the points' median depth when no plane fits
lidar_inlier_distance_per_m: 0.003  # m per m of range added to lidar_inlier_distance

# --- coverage (CoverageConfig)
coverage_max_distance: 20.0    # m from the camera a triangle is seen within
coverage_max_incidence: 1.0472 # rad (60 deg) between the view ray and the surface normal, at most
required_resolution: 10.0      # mm per pixel the share "at the required resolution" asks for
coverage_samples: 4            # points tested per triangle: 1 or 4
coverage_two_sided: false      # count triangles seen from behind too
coverage_threads: 0            # threads (0: one per core)

# --- outputs
coverage_period: 2.0     # s (wall clock), at most: ~coverage and ~covered_share, recomputed only
                         # when the footprints or the mesh changed
marker_size: 0.3         # m; diameter of the spheres on ~footprints, height of their text
save_directory: ""       # folder ~save writes to when the request names none
diagnostic_period: 1.0   # s (wall clock) between /diagnostics messages
warning_period: 5.0      # s between repeats of a throttled warning
