// The facade the ROS adapters and the offline runner call: IMU and feature frames in, state out.
// CONTRACT (filled in by the filter work, issue 4): the signatures below are what the nodelets and
// the offline runner code against; extend, do not break.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/frontend/feature_frame.h"
#include "mono_msckf/core/imu/imu_types.h"
#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

struct EstimatorOptions;  // defined in core/estimator_options.h (validate(), print())

// Camera-IMU extrinsics: q_b_c rotates camera-frame vectors into the body (IMU) frame,
// p_c_in_b is the camera origin in the body frame (EuRoC's T_BS).
struct Extrinsics {
  Quaternion q_b_c;
  Vec3 p_c_in_b = Vec3::Zero();
};

enum class Health { kOk, kNotInitialized, kDiverged };

struct BackendTimings {  // milliseconds, one frame
  double propagate_ms = 0.0, augment_ms = 0.0, triangulate_ms = 0.0, update_ms = 0.0, prune_ms = 0.0,
         total_ms = 0.0;
};

struct EstimatorOutput {
  bool initialized = false;
  bool just_initialized = false;
  Health health = Health::kNotInitialized;
  std::string health_message;
  ImuState state;                                   // at the frame time
  Extrinsics extrinsics;
  Eigen::Matrix<double, 15, 15> P_imu;              // IMU error-state covariance [dth dv dp dbg dba]
  int features_used = 0;                            // in this frame's update
  std::vector<Vec3> points_in_w;                    // points triangulated this frame
  BackendTimings timings;
};
}  // namespace mono_msckf
