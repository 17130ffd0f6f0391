# A defect seen in a camera image.

# Stamp of the image in which the defect was seen, and its camera frame.
std_msgs/Header header

# Detector confidence in [0, 1].
float32 score

# What was found, e.g. "corrosion", "crack", "coating damage".
string label
