# tsdf_mapper: TSDF mapping and meshing of the LiDAR sweeps. Defaults are those
# of IntegratorConfig::forLidar(icp_enabled) and MesherConfig::forLidar(icp_enabled)
# (include/hull_modelling/tsdf/) and of the node (src/nodes/tsdf_mapper_node.cpp).
# The sensor pose world_frame <- the sweep's frame comes from tf, looked up across
# each sweep.

# --- frames and inputs
world_frame: hull        # map frame: `hull` moves with the vessel, so tides and waves do not
                         # smear the model; needs hull -> <robot>/odom on tf (marker alignment).
                         # Set <robot>/odom to map in the robot's own odometry frame instead.
robot: mav               # frame prefix of the defaults below
# base_frame: mav/base_link             # default "<robot>/base_link": the pose on ~corrected_odom
# corrected_frame: mav/base_link_corrected  # default "<robot>/base_link_corrected"
# odom_frame: mav/odom                  # default "<robot>/odom": holds the take-off point until
#                                       # world_frame exists
publish_corrected_tf: true  # publish world_frame -> corrected_frame (the ICP-corrected base_frame)
tf_timeout: 0.2          # s to wait for the pose at the end of a sweep; without it the sweep is dropped
deskew: true             # place each point with the pose at its own time (field t)
deskew_samples: 3        # poses looked up across a sweep and interpolated (at least 2)

# --- map (TsdfLayer)
voxel_size: 0.15         # m, voxel edge
voxels_per_side: 16      # voxels along a block's side

# --- integration (IntegratorConfig)
truncation_voxels: 3.5   # truncation distance in voxels
behind_truncation_voxels: 1.0  # with normal_distance, the band ends this many voxels behind the
                               # surface (at most truncation_voxels; 0: at the truncation): keeps
                               # thin parts (railings) free of spurious surfaces; distances along
                               # the ray keep the whole truncation behind the surface
max_range: 50.0          # m; farther points are dropped
robot_radius: 0.55       # m; closer points belong to the robot and are dropped
height_threshold: 1.5    # m; nothing is integrated until the sensor climbs this high
height_from_first_sweep: true  # the threshold counts from the sensor height of the first sweep
                               # received (take-off point); false: from z = 0 of world_frame
takeoff_radius: 3.0      # m; integration also starts once the sensor is this far (horizontally)
                         # from the take-off point: a bag recorded in flight (0: off)
max_weight: 1000.0       # cap on a voxel's accumulated weight
weight_min_range: 1.0    # m; weight 1 / max(range, this)^2
weight_drop_off: false   # true: behind the surface the weight falls linearly to 0 at the band's
                         # end; with range noise that sets the surface a millimetre behind the
                         # returns, and ICP against the map drifts after it (0.2 deg of tilt)
normal_distance: true    # distance to the tangent plane of each return (normal from the sweep's
                         # grid) instead of along the ray: exact where a voxel sees rays on one
                         # side only, as at the border of a view, and a sharper model, with or
                         # without ICP (false: along the rays)
normal_max_range_jump: 0.05     # grid neighbours whose range differs by more than this fraction
                                # of the point's are across a depth edge and not used
normal_min_cos_incidence: 0.1   # flatter normals (cosine to the ray) fall back to the ray distance
normal_max_off_plane_voxels: 0.5  # a grid neighbour farther than this (voxels) from the tangent
                                  # plane (an edge, a thin part) leaves the normal out
normal_footprint: true   # with normal_distance, each return also fills its share of the surface
                         # (halfway to its grid neighbours, on its tangent plane): far returns,
                         # spaced wider than a voxel, leave no gaps
footprint_max_voxels: 3.0  # the widest neighbour spacing (voxels) a footprint fills
carve_free_space: false  # also update the free space along the whole ray
integrator_threads: 2    # threads of the integrator (>= 1)

# --- mesh (MesherConfig)
mesh_period: 1.0         # s (wall clock) between mesh updates; 0: only on ~generate_mesh
mesh_min_weight: 0.0001  # a cube is meshed when its 8 voxels have at least this weight
mesh_max_crossing_jump_voxels: 2.0  # a cube is not meshed where the surface crosses an edge
                                   # whose distances differ by more than this many voxels (views
                                   # that disagree; meant for normal_distance); 0: off
colour_mode: height      # vertex colours: fused | intensity | height | none (LiDAR: no fused colour)
intensity_min: 0.0       # intensity shown black (colour_mode intensity)
intensity_max: 255.0     # intensity shown white (colour_mode intensity)
height_min: 0.0          # m, z shown blue (colour_mode height); height_min >= height_max:
height_max: 0.0          # m, z shown red                         the mesh's own z range
mesher_threads: 0        # threads of the mesh update; 0: one per core
mesh_alpha: 1.0          # opacity of the mesh markers

# --- ICP against the TSDF (TsdfIcpConfig): each sweep is aligned to the map before it is
# integrated; the correction accumulates and the corrected pose goes to ~corrected_odom
icp_enabled: true                    # align each sweep before integrating it
icp_min_map_sweeps: 10               # ICP starts once this many sweeps were integrated
icp_iterations: 15                   # Gauss-Newton iterations at most
icp_max_points: 1000                 # valid points of a sweep used (subsampled)
icp_min_range: 0.55                  # m; nearer points are not used
icp_max_range: 50.0                  # m; farther points are not used
icp_min_weight: 0.0001               # a voxel takes part in the interpolation with at least this weight
icp_max_correspondence_distance: 0.4 # m; points farther from the surface are unmatched (< truncation)
icp_robust_scale: 0.1                # m; scale of the Cauchy weight
icp_min_points: 100                  # fewer matched points: rejected
icp_min_inlier_fraction: 0.25        # fewer matched / used points at the solution: rejected
icp_min_observability: 0.01          # eigenvalue of the normalised Hessian for an observed direction
icp_min_constrained_directions: 3    # fewer observed pose directions (of 6): rejected
icp_max_translation_step: 0.5        # m; a larger move: rejected
icp_max_rotation_step: 0.1           # rad; a larger rotation: rejected
icp_convergence_translation: 0.001   # m; iterations stop below this step
icp_convergence_rotation: 0.0001     # rad; iterations stop below this step
icp_threads: 1                       # threads evaluating the residuals (>= 1)

# --- ESDF (EsdfConfig), for planners; ~esdf_slice is a horizontal slice of it
esdf_enabled: true               # keep an ESDF beside the TSDF
esdf_period: 1.0                 # s (wall clock) between ESDF updates; 0: only on ~generate_esdf
esdf_slice_height: 1.0           # m, z of ~esdf_slice in world_frame
esdf_max_distance: 3.0           # m; distances are propagated this far from the surface
esdf_min_weight: 0.0001          # TSDF voxels with less weight are unknown
esdf_fixed_band_voxels: 1.0      # |TSDF| within this many voxels is taken as exact
esdf_site_tolerance_voxels: 0.0  # a band value that moved less than this (voxels) is kept;
                                 # 0: the incremental ESDF equals a full recomputation exactly
esdf_full_update_fraction: 0.5   # an update that would re-read more than this fraction of the
                                 # TSDF blocks recomputes the whole ESDF (same field); >= 1: never

# --- refinement of the mesh written by ~save_mesh (RefineConfig; the options of
# refine_mesh, prefixed refine_)
refine_saved_mesh: true                  # false: ~save_mesh writes the raw marching-cubes mesh
refine_remove_small_components: true     # remove isolated parts
refine_min_component_area_fraction: 0.01 # ... whose area is below this fraction of the largest part's
refine_min_component_triangles: 200      # ... or with fewer triangles
refine_fill_holes: true                  # close holes
refine_max_hole_perimeter: 2.0           # m; border loops up to this length are closed
refine_fair_holes: true                  # bend hole patches to continue the surface
refine_smoothing: taubin                 # none | taubin | bilateral (smoothing without shrinking)
refine_smoothing_iterations: 10          # Taubin steps or bilateral passes
refine_taubin_lambda: 0.5                # Taubin shrinking step (0, 1)
refine_taubin_mu: -0.53                  # Taubin inflating step (-1, -lambda)
refine_smooth_border: true               # border vertices move along the border (else fixed)
refine_color_mode: keep                  # keep | height | intensity | uniform
refine_color_map: viridis                # viridis | turbo | grey
refine_color_min: 0.0                    # value at the start of the colour map (min >= max: auto)
refine_color_max: 0.0                    # value at the end of the colour map

# --- reporting
status_period: 1.0       # s (wall clock) between /diagnostics messages at most (0: after every sweep)
stats_period: 10.0       # s (wall clock) between statistics lines (0: none)
warning_period: 5.0      # s between repeats of a throttled warning
