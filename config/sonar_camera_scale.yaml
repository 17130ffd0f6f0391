# sonar_camera_scale: the metric scale of mono_odometry from the sonar
# (fusion::SonarCameraScaleConfig and the node's own). Loaded by
# launch/sonar_camera_scale.launch.

# --- the node
robot: auv               # frame prefix of the default metric_frame
# metric_frame: auv/vo_metric  # default "<robot>/vo_metric": ~scaled_odom's frame
tf_timeout: 0.5          # s to wait for the camera <- sonar transform at the first ping
diagnostic_period: 1.0   # s (wall) between /diagnostics messages
warning_period: 5.0      # s between repeats of a throttled warning

# --- matching beams to features
vertical_aperture_deg: 20.0  # deg, the sonar's elevation fan
max_pixels: 3.0          # px from a beam's image segment to its feature
max_extrapolation: 0.3   # s a ping may lie past the last frame (or before the first)

# --- the scale estimate (maximum likelihood over a sliding window)
window_seconds: 5.0      # s of ratios in the window
half_life: 1.0           # s over which a ratio's weight halves, so the estimate follows the odometry's
                         # drift (0: the window's ratios weigh alike)
max_ratios: 5000         # ratios kept, at most
confidence: 0.95         # two-sided confidence of the interval outside which ratios are rejected
min_matches: 3           # a ping with fewer matches leaves the estimate as it was (stale)
min_inliers: 5           # inliers in the window for an estimate
jump_fraction: 0.1       # a batch disagrees when its median lies outside the interval and this far
                         # (relative) from the estimate;
jump_batches: 3          # this many in a row restart the window (the odometry's scale jumped)

# --- the sonar's detector (sonar_mapper's, with a higher gate: the scale wants the surest
#     returns; config/sonar_mapper.yaml says more)
speckle_range_bins: 3
speckle_beams: 3
cfar: so
cfar_pfa: 0.1
cfar_training_length: 0.8
cfar_guard_length: 0.2
cfar_training_cells: 40
cfar_guard_cells: 10
cfar_os_rank: 0.75
sample_gamma: 0.5
min_intensity: 130.0
sonar_min_range: 0.3
window_beams: 11
window_tolerance: 0.1
window_min_returns: 3
vertical_offset: 0.0
