# Intensity samples of a sonar image (mirrors marine_acoustic_msgs/SonarImageData).
#
# Stored range-bin major: the sample of range bin r and beam b is element
# r * beam_count + b, each element dtype-sized, in the byte order below.

uint32 DTYPE_UINT8=0
uint32 DTYPE_INT8=1
uint32 DTYPE_UINT16=2
uint32 DTYPE_INT16=3
uint32 DTYPE_UINT32=4
uint32 DTYPE_INT32=5
uint32 DTYPE_UINT64=6
uint32 DTYPE_INT64=7
uint32 DTYPE_FLOAT32=8
uint32 DTYPE_FLOAT64=9

bool is_bigendian
uint32 dtype
uint32 beam_count
uint8[] data
