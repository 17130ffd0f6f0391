# Metric scale of monocular visual SLAM, estimated from sonar/camera matches.

std_msgs/Header header

# Maximum-likelihood scale (metres per SLAM unit) and its standard deviation.
float64 scale
float64 standard_deviation

# Bounds of the confidence interval used to reject outlier matches.
float64 confidence_lower
float64 confidence_upper

uint32 matches_used
uint32 matches_rejected

# True when no fresh match has updated the estimate recently.
bool stale
