# marker_frame: the hull frame from sightings of the marker bundle. Defaults are
# those of the frames module's configs (include/hull_modelling/frames/) and of
# the node (src/nodes/marker_frame_params.h).

# --- frames and outputs
robot: mav               # frame prefix of the default odom_frame
world_frame: hull        # the frame the reference marker defines
# odom_frame: mav/odom   # default "<robot>/odom": the alignment world_frame -> odom_frame
# camera_frame: ""       # default: the image's frame_id (an optical frame: z forward, x right, y down)
publish_tf: true         # world_frame -> odom_frame on tf (stops if another node publishes odom_frame's parent)
publish_rate: 10.0       # Hz: the alignment on tf between sightings, stamped now (0: at sightings only)
tf_timeout: 0.1          # s to wait for odom_frame <- camera at an image's stamp
status_period: 1.0       # s (wall clock) between /diagnostics messages
warning_period: 5.0      # s between repeats of a throttled warning

# --- the bundle: the reference marker defines world_frame (origin at its centre,
# x along its rows to the right as seen from the front, y into the surface, z
# towards its top edge); further markers fixed to the structure have poses
# relative to that: xyz (m) and rpy (rad, fixed axes x, y, z of world_frame),
# all zero being the reference marker's own pose.
reference_family: tag36h11   # libapriltag family or OpenCV ArUco dictionary (DICT_4X4_50, ...)
reference_id: 0
reference_size: 0.4          # m, side of the black square (the simulator's)
markers: []                  # e.g. [{id: 1, size: 0.3, xyz: [0.0, 0.0, -2.0], rpy: [0.0, 0.0, 0.0]}]

# --- detection (DetectorConfig)
decimation: 2.0          # libapriltag quad_decimate (1: full resolution, slower, sees smaller tags)
blur: 0.0                # libapriltag quad_sigma, px
refine_edges: true       # libapriltag refine_edges; ArUco sub-pixel corners
sharpening: 0.25         # libapriltag decode_sharpening
max_hamming: 2           # corrected bits accepted
threads: 1               # libapriltag threads
min_decision_margin: 0.0 # AprilTag detections below it are dropped
min_contrast: 15         # grey levels a region must span to be segmented (lower for dim underwater views)
corner_refinement: true  # corners from lines fitted to sub-pixel edges along the sides
gamma: 2.2               # of the camera's grey levels (1: a linear machine-vision camera)

# --- pose (PoseConfig)
max_reprojection_error: 1.5  # px RMS
max_ambiguity: 0.5           # second solution's error ratio above which a view is ambiguous
ambiguity_angle: 0.0087      # rad: solutions closer than this count as one
corner_sigma: 0.1            # px, the floor of the corner noise in the weights
max_position_sigma: 0.03     # m: less well-conditioned views are rejected (frontal views of a small tag)
min_side: 12.0               # px: smaller markers in the image are not used
iterations: 15               # refinement iterations

# --- alignment (AlignmentConfig)
drift_translation: 0.01  # m per sqrt(s): the odometry's drift between sightings
drift_rotation: 0.001    # rad per sqrt(s)
max_distance: 12.0       # m: farther sightings are not used
max_incidence: 1.22      # rad (70 deg): more oblique sightings are not used
gate_distance: 0.25      # m: a sighting that moves the camera more is inconsistent
gate_angle: 0.05         # rad
restart_after: 3         # inconsistent sightings in a row that agree restart the estimate
time_jump: 1.0           # s: stamps going back more restart it (a bag loops)
