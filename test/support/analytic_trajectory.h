// A smooth analytic trajectory (sinusoids in position and in ZYX Euler angles) with exact
// derivatives, and the noiseless IMU readings it implies. Test ground truth for the IMU core and
// the feature-level simulator.
#pragma once

#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {
namespace testing_support {

struct TrajectoryPoint {
  double t_s = 0.0;
  Quaternion q_w_b;
  Vec3 p_b_in_w, v_b_in_w, a_b_in_w;   // position, velocity, acceleration (world)
  Vec3 omega_b;                         // angular velocity of body wrt world, body frame
  Vec3 specific_force_b;                // what a perfect accelerometer reads: R_b_w (a - g)
};

struct SinusoidParams {
  Vec3 amplitude = Vec3::Zero();
  Vec3 omega_rad_s = Vec3::Zero();
  Vec3 phase_rad = Vec3::Zero();
  Vec3 offset = Vec3::Zero();
  Vec3 rate = Vec3::Zero();  // constant drift per second added to each axis (e.g. a yaw spin)
};

class AnalyticTrajectory {
 public:
  // position(t) = offset + rate t + amplitude .* sin(omega t + phase) per axis, likewise for the
  // (roll, pitch, yaw) Euler angles of R_w_b = Rz(yaw) Ry(pitch) Rx(roll).
  AnalyticTrajectory(const SinusoidParams& position, const SinusoidParams& euler,
                     const Vec3& gravity_in_w = Vec3(0, 0, -9.81));
  // Angular rates up to ~2 rad/s, speeds ~1-2 m/s: the accuracy test motion of the IMU core.
  static AnalyticTrajectory lively();

  TrajectoryPoint at(double t_s) const;
  ImuSample imu(double t_s) const;  // noiseless, zero bias
  ImuState state(double t_s) const;  // zero biases

 private:
  SinusoidParams position_, euler_;
  Vec3 gravity_;
};

}  // namespace testing_support
}  // namespace mono_msckf
