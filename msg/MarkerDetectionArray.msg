# The markers found in one image and the camera's pose in the hull frame.
Header header                   # the image's stamp and optical frame
MarkerDetection[] detections
bool pose_valid
string reason                   # why the pose was rejected (pose_valid false)
geometry_msgs/Pose camera_pose  # the optical frame in the hull frame (when pose_valid)
float64 reprojection_error      # RMS over the corners used, px
float64 ambiguity               # best / second solution error ratio (0: none)
float64 position_sigma          # m, the camera position's worst-direction standard deviation
float64 distance                # m, to the nearest marker used
float64 incidence               # rad, of the line of sight on that marker
int32 markers_used
string alignment                # what the alignment made of the sighting (accepted, restarted, ...)
