# An imaging sonar ping (mirrors marine_acoustic_msgs/ProjectedSonarImage).
#
# header.stamp is the time of transmission; header.frame_id the sonar frame.

std_msgs/Header header

PingInfo ping_info

# Unit vector of each beam in the sonar frame, z forward and x up, so a beam
# at azimuth a of a one-row sonar is (0, -sin(a), cos(a)).
geometry_msgs/Vector3[] beam_directions

# Centre of each range bin, metres.
float32[] ranges

SonarImageData image
