// Camera-IMU extrinsics: a type shared by the front-end, the filter and the initializers.
#pragma once

#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

// Camera-IMU extrinsics: q_b_c rotates camera-frame vectors into the body (IMU) frame,
// p_c_in_b is the camera origin in the body frame (EuRoC's T_BS).
struct Extrinsics {
  Quaternion q_b_c;
  Vec3 p_c_in_b = Vec3::Zero();
};

}  // namespace mono_msckf
