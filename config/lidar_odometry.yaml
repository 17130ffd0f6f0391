# lidar_odometry: LiDAR-only edge odometry. Defaults are those of FeatureConfig
# and OdometryConfig (include/hull_modelling/odometry/) and of the node
# (src/nodes/lidar_odometry_node.cpp). The extrinsic base_frame <- sensor comes
# from tf, looked up once for the frame of the first sweep.

# --- frames and outputs
robot: mav              # frame prefix of the defaults below
# odom_frame: mav/odom        # default "<robot>/odom"
# base_frame: mav/base_link   # default "<robot>/base_link"; the pose published is this frame's
publish_tf: true        # publish odom_frame -> base_frame on tf
tf_timeout: 0.5         # s to wait for the extrinsic of the first sweep; without it the sweep is skipped
local_map_period: 1.0   # s (wall clock) between local map messages on ~local_map
stats_period: 10.0      # s (wall clock) between statistics lines (0: none)
warning_period: 5.0     # s between repeats of a throttled warning

# --- feature extraction (FeatureConfig)
r_min: 0.5              # m; closer returns are dropped
r_max: 80.0             # m; farther returns are dropped
robot_radius: 0.55      # m; returns within it (around the sensor) belong to the robot
scan_lines: 64          # lines of an unorganized cloud without a ring field (organized
                        # clouds use their rows, others their ring field)
vertical_fov: 0.785398  # rad; elevation span over which an unorganized cloud is split
curvature_neighbours: 5 # points on each side for the LOAM curvature (FeatureConfig::neighbours)
sectors: 6              # sectors per scan line
edges_per_sector: 6     # at most this many edges per sector
curvature_threshold: 0.005 # LOAM curvature (dimensionless) above which a point is an edge
planes: true            # also extract planar (surface) points and use point-to-plane terms
planes_per_sector: 2    # planar points per sector
plane_threshold: 0.002  # curvature (dimensionless) below which a point is planar
occlusion_ratio: 0.1    # range jump (fraction of the range) that starts an occlusion boundary
parallel_ratio: 0.05    # range step (fraction) to both neighbours of a beam nearly parallel to the surface
max_gap: 2              # columns allowed between consecutive valid points of a line
top_edges_per_sector: 30  # organized sweeps: edges at the top of steep surfaces in each column
                        # (deck edge, quay edge, post tops) per sector; they fix the height
                        # that edges along the lines (on vertical structure) leave open (0: none)

# --- mapping (OdometryConfig)
map_cell_size: 10.0     # m; cells of the global map hash
map_voxel_size: 0.2     # m; one edge point per voxel
local_map_radius: 50.0  # m around the robot
local_map_update_distance: 1.0  # m moved before the local map is rebuilt
local_map_update_angle: 0.2     # rad turned before the local map is rebuilt
local_map_update_sweeps: 5      # sweeps before the local map is rebuilt
asynchronous_mapping: true      # map updates in their own thread, never delaying the pose

# --- registration (OdometryConfig)
neighbours: 8           # k nearest map points of the line (and plane) fits
max_neighbour_distance: 1.0  # m; farther neighbours give no correspondence
linearity: 3.0          # largest / second eigenvalue of a line fit (at least)
planarity: 0.1          # smallest / second eigenvalue of a plane fit (at most)
max_fit_spread: 0.05    # m; standard deviation across a fitted line or plane (at most)
min_fit_extent: 0.1     # m; standard deviation along a fitted line or plane (at least)
association_passes: 2   # re-association passes per sweep
solver_iterations: 5    # Ceres iterations per pass
correspondence_sigma: 0.05  # m; expected point-to-line (plane) distance
robust_loss: 0.1        # m; Cauchy loss scale
near_range: 20.0        # m; a correspondence weighs 1 / (1 + range / near_range)
consistency_sigma: 0.0  # m; each map point keeps the running mean square s of the residuals
                        # it took part in, and a correspondence also weighs
                        # sigma^2 / (sigma^2 + s): parts of the scene that move against the
                        # rest (quays seen from a rolling ship) fade out. 0: off (default;
                        # 0.05 was tried on surveys in waves and did not help reliably)
consistency_rate: 0.05  # fraction by which s moves towards each sweep's squared residual, (0, 1]
prior_translation_sigma: 0.03  # m per sweep; constant-velocity motion prior
prior_rotation_sigma: 0.01    # rad per sweep
min_edges: 40           # fewer edges: featureless, warn and follow the motion prior
weak_direction_ratio: 1.0  # warn when the scene fixes a direction of the pose less than this
                        # fraction of the motion prior (eigenvalues of the registration's
                        # information whitened by the prior); 8 m off a flat hull side the
                        # position along the ship gets 0.003-0.04 (the height too without
                        # top edges), in a hall 30 (0: off)
deskew: true            # deskew each sweep with the motion estimate and the per-point time
refine_after_deskew: true  # register once more after deskewing with the motion found
threads: 1              # Ceres threads
