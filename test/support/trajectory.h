// The feature-level simulator's view of the analytic sinusoid trajectory (support/analytic_trajectory.h):
// its parameters in the simulator's terms, and samples without gravity-dependent quantities.
#pragma once

#include <Eigen/Core>

#include "mono_msckf/core/imu/imu_types.h"
#include "support/analytic_trajectory.h"

namespace mono_msckf {
namespace test {

struct TrajectorySample {
  Quaternion q_w_b;
  Vec3 p_b_in_w = Vec3::Zero();
  Vec3 v_b_in_w = Vec3::Zero();
  Vec3 a_in_w = Vec3::Zero();     // kinematic acceleration (no gravity)
  Vec3 w_in_b = Vec3::Zero();     // body angular velocity
};

struct SinusoidTrajectoryParams {
  Vec3 center = Vec3(0.0, 0.0, 1.5);          // m
  Vec3 amplitude_m = Vec3(1.2, 1.0, 0.3);
  Vec3 omega_rad_s = Vec3(0.5, 0.7, 0.9);
  Vec3 phase_rad = Vec3(0.0, 1.0, 2.0);
  Vec3 euler_amplitude_rad = Vec3(0.15, 0.15, 1.2);   // roll, pitch, yaw
  Vec3 euler_omega_rad_s = Vec3(0.9, 1.1, 0.35);
  Vec3 euler_phase_rad = Vec3(0.3, 0.0, 0.5);
  double yaw_rate_rad_s = 0.0;                  // constant yaw drift added to the sinusoid

  // Roll and pitch of +-0.5 rad at 1.5-1.7 rad/s (EuRoC "medium"-like): the rotation that makes the
  // lever arm, t_d and the intrinsics observable.
  SinusoidTrajectoryParams& makeAgile() {
    euler_amplitude_rad = Vec3(0.5, 0.5, 1.2);
    euler_omega_rad_s = Vec3(1.5, 1.7, 0.6);
    return *this;
  }
};

class SinusoidTrajectory {
 public:
  explicit SinusoidTrajectory(const SinusoidTrajectoryParams& p = SinusoidTrajectoryParams());
  TrajectorySample at(double t) const;
  const SinusoidTrajectoryParams& params() const { return p_; }

 private:
  SinusoidTrajectoryParams p_;
  testing_support::AnalyticTrajectory analytic_;
};

}  // namespace test
}  // namespace mono_msckf
