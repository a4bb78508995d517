// IMU sample, IMU nominal state and IMU noise model.
//
// Units: seconds, rad/s, m/s^2, metres. Time is a double in seconds everywhere in the core;
// ROS and EuRoC nanoseconds are converted at the edge.
// The IMU error state is ordered [dtheta, dv, dp, dbg, dba] (paper eq. 26); dtheta is the
// world-frame rotation error of q_w_b (see math/quaternion.h for the convention).
#pragma once

#include <string>

#include <Eigen/Core>

#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

constexpr int kImuErrorDim = 15;
// Offsets of each block inside the IMU error state.
constexpr int kErrTheta = 0;
constexpr int kErrVel = 3;
constexpr int kErrPos = 6;
constexpr int kErrBg = 9;
constexpr int kErrBa = 12;

using Mat15 = Eigen::Matrix<double, kImuErrorDim, kImuErrorDim>;
using Vec15 = Eigen::Matrix<double, kImuErrorDim, 1>;

// One IMU reading: raw gyro and accelerometer (specific force), body frame.
struct ImuSample {
  double t_s = 0.0;
  Vec3 gyro_rad_s = Vec3::Zero();
  Vec3 accel_m_s2 = Vec3::Zero();

  bool allFinite() const { return std::isfinite(t_s) && gyro_rad_s.allFinite() && accel_m_s2.allFinite(); }
};

// Nominal IMU state (paper eq. 21).
struct ImuState {
  double t_s = 0.0;
  Quaternion q_w_b;                       // body -> world
  Vec3 v_b_in_w = Vec3::Zero();           // m/s
  Vec3 p_b_in_w = Vec3::Zero();           // m
  Vec3 bg_rad_s = Vec3::Zero();           // gyro bias
  Vec3 ba_m_s2 = Vec3::Zero();            // accelerometer bias

  bool allFinite() const {
    return std::isfinite(t_s) && q_w_b.allFinite() && v_b_in_w.allFinite() && p_b_in_w.allFinite() &&
           bg_rad_s.allFinite() && ba_m_s2.allFinite();
  }
};

// x "plus" an IMU error state dx ordered as above: the rotation error is applied on the left
// (world frame, q <- Exp(dtheta) (x) q), the rest added.
ImuState applyImuError(const ImuState& x, const Vec15& dx);

// Continuous-time noise densities, as in Kalibr / EuRoC imu0/sensor.yaml.
struct ImuNoise {
  double gyro_noise_density = 1.6968e-4;   // rad/s/sqrt(Hz)      (n_g)
  double accel_noise_density = 2.0e-3;     // m/s^2/sqrt(Hz)      (n_a)
  double gyro_random_walk = 1.9393e-5;     // rad/s^2/sqrt(Hz)    (n_wg)
  double accel_random_walk = 3.0e-3;       // m/s^3/sqrt(Hz)      (n_wa)

  // Empty when valid, otherwise names the offending field.
  std::string validate() const;
};

}  // namespace mono_msckf
