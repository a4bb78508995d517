# One tracked feature in one image (mirrors mono_msckf::FeatureObservation).
# Named ImageFeature, not Feature, so the generated C++ type cannot clash with core types in the
# same namespace (catkin generates messages into namespace mono_msckf).
uint8 GATE_NEW=0                # detected in this frame, no gate decision yet
uint8 GATE_INLIER=1             # ORB descriptor distance below the gate threshold
uint8 GATE_AMBIGUOUS_INLIER=2   # accepted by the gate but with a distance close to the threshold

uint64 id              # stable track id, never reused
float64 u              # undistorted normalized image coordinate x/z (camera frame, unitless)
float64 v              # undistorted normalized image coordinate y/z (camera frame, unitless)
float32 px_x           # raw (distorted) pixel column [px]
float32 px_y           # raw (distorted) pixel row [px]
uint32 track_length    # frames this id has been seen in, this one included
uint8 gate             # ORB gate result, one of GATE_*
