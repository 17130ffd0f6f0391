# sonar_mapper: the acoustic inspection map of the forward-looking sonar. Defaults
# are those of SonarMapperConfig, DetectorConfig, CfarConfig and InspectionMapConfig
# (include/hull_modelling/sonar/) and of the node (src/nodes/sonar_mapper_node.cpp).
# The detector and map parameters are offline_model --pipeline sonar's options
# too (--cfar-pfa for cfar_pfa, ...). The sonar pose world_frame <- the ping's
# frame comes from tf at each ping's stamp.

# --- frames and inputs
world_frame: hull        # map frame: `hull` moves with the vessel, so tides and waves do not
                         # smear the map; needs hull -> <robot>/odom on tf (marker alignment).
                         # Set <robot>/odom to map in the robot's own odometry frame instead.
robot: auv               # frame prefix of the default odom_frame
# odom_frame: auv/odom   # default "<robot>/odom"
odom_fallback: true      # until world_frame exists on tf, map in odom_frame (the map restarts
                         # in world_frame once it appears); false: drop the pings as waiting
tf_timeout: 0.1          # s to wait for the pose at a ping's stamp; pings arriving meanwhile are
                         # dropped as busy, a ping without a pose is skipped

# --- outputs
publish_rate: 2.0        # Hz, at most: ~map_markers and ~cloud (while subscribed) and ~coverage,
                         # each only when the map changed
colour_by: depth         # colour of the voxels in ~map_markers: depth (z) or hits (points in it)
diagnostic_period: 1.0   # s (wall clock) between /diagnostics messages
stale_timeout: 2.0       # s (wall clock) without a ping before the status warns of stale input
save_directory: ""       # folder ~save_map writes to when the request names none
warning_period: 5.0      # s between repeats of a throttled warning

# --- despeckle (DetectorConfig)
speckle_range_bins: 3    # median filter over this many range bins (odd; 1: off)
speckle_beams: 3         # and this many beams (odd; 1: off)

# --- returns along each beam: CFAR over range (CfarConfig), then the gates
cfar: so                 # ca (cell averaging), so (smallest-of), go (greatest-of) or os (ordered statistic)
cfar_pfa: 0.1            # false-alarm rate, of the samples' power (see sample_gamma)
cfar_training_length: 0.8  # m, all training cells (half on each side), in each ping's own bin
                           # spacing; 0: cfar_training_cells as they are
cfar_guard_length: 0.2   # m, all guard cells; 0: cfar_guard_cells as they are
cfar_training_cells: 40  # with cfar_training_length 0 (even, >= 2)
cfar_guard_cells: 10     # with cfar_guard_length 0 (even)
cfar_os_rank: 0.75       # os: the order statistic used, as a fraction of the training cells
sample_gamma: 0.5        # the samples are echo amplitudes to this power (the display gamma; the
                         # Oculus's is about 0.5; 1: linear amplitudes); CFAR tests their power
min_intensity: 80.0      # 8-bit scale; weaker detections are dropped (raise it for a sonar kept
                         # level that meets the hull obliquely: its weak leading edges are placed
                         # too near)
sonar_min_range: 0.3     # m; nearer bins (the near-field ringing) are not searched
vertical_offset: 0.0     # m added along the sonar's x (up) to each return on the zero-elevation plane

# --- outlier window across neighbouring beams
window_beams: 11         # beams in the window (odd, centred on the beam; 1: off)
window_tolerance: 0.1    # m; a return farther than this from the window's median range is dropped
window_min_returns: 3    # returns the window needs for its return to be kept

# --- map (InspectionMapConfig)
map_resolution: 0.1      # m, voxel edge of the inspection map
map_min_points: 0        # points a voxel needs to be occupied; 0: max(2, round(map_resolution /
                         # 0.02)), the points one ping puts in a voxel at the inspection range
cloud_resolution: 0.02   # m, cell of the dense cloud's voxel filter (one point, the mean, per cell)
