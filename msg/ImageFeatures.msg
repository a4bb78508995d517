# The front-end's output for one image (mirrors the core struct mono_msckf::FeatureFrame; named
# ImageFeatures because a message called FeatureFrame would generate a second C++ type
# mono_msckf::FeatureFrame and clash with the core struct). Published by ImageProcessorNodelet on
# `features`, consumed by MsckfNodelet.
std_msgs/Header header        # stamp = image time; frame_id = camera frame
ImageFeature[] features
float64 max_displacement_px   # largest displacement of features tracked from the previous frame [px]; < 0 if none
int32 num_tracked             # features carried over from the previous frame
# Front-end wall time per stage for this frame [ms]
float64 detect_ms
float64 track_ms
float64 ransac_ms
float64 orb_gate_ms
float64 total_ms
