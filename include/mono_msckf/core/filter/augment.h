// Propagation to an image time and state augmentation with a clone at that exact time.
#pragma once

#include <string>

#include "mono_msckf/core/filter/state.h"
#include "mono_msckf/core/imu/imu_buffer.h"
#include "mono_msckf/core/imu/propagator.h"

namespace mono_msckf {

// Transition and noise of several consecutive IMU steps composed into one:
// Phi = Phi_n ... Phi_1, Q <- Phi_i Q Phi_i^T + Q_i. Applying (Phi, Q) once to the covariance is
// algebraically identical to applying every step (test_filter_propagation checks it), and costs
// one pass over the clone columns per frame instead of one per IMU sample.
struct AccumulatedTransition {
  Mat15 Phi = Mat15::Identity();
  Mat15 Q = Mat15::Zero();
  void add(const Mat15& Phi_i, const Mat15& Q_i);
};

// Propagates the nominal IMU state from s->imu.t_s to t_s with the buffered IMU (interpolated at
// both ends, ImuBuffer::between) and the covariance with the composed transition.
// False (state untouched) if the buffer does not cover the interval or a step is refused; the
// reason goes to *why.
bool propagateTo(const ImuPropagator& propagator, const ImuBuffer& imu, double t_s, FilterState* s,
                 std::string* why);

// Appends a clone of the current IMU pose (s->imu must already be at the image time t_cam + t_d).
// The clone error is [dtheta, dp] of the IMU plus, when t_d is estimated, the pose change an error
// of t_d makes: the true clone is the pose at t_cam + t_d + dt_d, i.e. dtheta += R_w_b omega_b dt_d
// and dp += v dt_d. So J = [I 0 0 0 0 | 0 | R_w_b omega_b; 0 0 I 0 0 | 0 | v] (IMU | extrinsics |
// t_d) and P_new = [P, P J^T; J P, J P J^T]. omega_b: the bias-corrected body angular rate at the
// image time (unused when t_d is not estimated).
void augmentClone(std::uint64_t id, FilterState* s, const Vec3& omega_b = Vec3::Zero());

}  // namespace mono_msckf
