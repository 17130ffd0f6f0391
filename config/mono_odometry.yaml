# mono_odometry: monocular visual odometry, up to scale (fusion::MonoOdometryConfig
# and the node's own). Loaded by launch/mono_odometry.launch.

# --- the node
robot: auv               # frame prefix of the default odom_frame
# odom_frame: auv/vo_odom  # default "<robot>/vo_odom": ~odom's frame, the current map's first keyframe
publish_tf: false        # also odom_frame -> the camera's optical frame on tf
time_jump: 1.0           # s; an image stamp this far back (a bag that loops) starts a new map;
                         # smaller regressions and repeats are skipped and counted
diagnostic_period: 1.0   # s (wall) between /diagnostics messages
warning_period: 5.0      # s between repeats of a throttled warning

# --- features
features: 1000           # ORB features per image
scale_factor: 1.2        # of the ORB pyramid
levels: 8                # of the ORB pyramid
clahe: true              # CLAHE contrast enhancement first (underwater images)
clahe_clip: 2.0          # CLAHE clip limit
clahe_tiles: 8           # CLAHE tiles across the image (and down)

# --- matching
max_hamming: 64          # largest descriptor distance of a match
ratio: 0.85              # best over second-best descriptor distance, at most
search_radius: 24.0      # px around a map point's predicted pixel

# --- initialisation (essential matrix)
init_min_parallax: 12.0  # px, median feature displacement
init_min_angle: 1.0      # deg, median triangulation angle
init_min_points: 60      # triangulated points

# --- tracking (PnP)
reprojection_px: 2.0     # px, inlier threshold
min_tracked: 25          # PnP inliers for a pose
lost_frames: 3           # failed frames in a row that start a new map (announced on ~new_map)

# --- keyframes and the local bundle adjustment (Ceres)
keyframe_ratio: 0.6      # a keyframe when fewer points than this share of the last's are tracked
keyframe_max_gap: 10     # frames, at most, between keyframes
min_point_angle: 1.0     # deg, triangulation angle of a new point
window: 5                # keyframes adjusted (the two oldest held fixed)
ba_iterations: 10        # iterations of the local bundle adjustment
max_keyframes: 10        # keyframes kept for the local map
