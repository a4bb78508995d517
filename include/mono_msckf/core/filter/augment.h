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

// Appends a clone of the current IMU pose (s->imu must already be at the image time). The clone
// error is [dtheta, dp] of the IMU, so the Jacobian J = [I 0 0 0 0; 0 0 I 0 0] on the IMU block and
// the new rows of P are J P: P_new = [P, P J^T; J P, J P J^T].
void augmentClone(std::uint64_t id, FilterState* s);

}  // namespace mono_msckf
