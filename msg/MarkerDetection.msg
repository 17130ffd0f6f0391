# One fiducial marker found in an image.
string family      # libapriltag family (tag36h11, ...) or OpenCV ArUco dictionary (DICT_4X4_50, ...)
int32 id
# Corners in raw image pixels (ROS convention: pixel centres at integers), in the
# tag frame's order: bottom left, bottom right, top right, top left.
float64[4] u
float64[4] v
int32 hamming             # corrected bits (ArUco: 0)
float64 decision_margin   # libapriltag's (ArUco: 0)
bool in_bundle            # one of the markers fixed to the structure
