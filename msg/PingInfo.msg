# Acoustic settings of one ping (mirrors marine_acoustic_msgs/PingInfo).

# Centre frequency of the transmitted pulse, Hz.
float32 frequency

# Speed of sound used to compute the ranges, m/s.
float32 sound_speed

# Beam widths in radians. Either empty (unknown), one element (the same for
# every beam) or one element per beam.
float32[] tx_beamwidths
float32[] rx_beamwidths
