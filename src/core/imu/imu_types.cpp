#include "mono_msckf/core/imu/imu_types.h"

#include <cmath>

namespace mono_msckf {

ImuState applyImuError(const ImuState& x, const Vec15& dx) {
  ImuState out = x;
  out.q_w_b = (Quaternion::exp(dx.segment<3>(kErrTheta)) * x.q_w_b).normalized();
  out.v_b_in_w += dx.segment<3>(kErrVel);
  out.p_b_in_w += dx.segment<3>(kErrPos);
  out.bg_rad_s += dx.segment<3>(kErrBg);
  out.ba_m_s2 += dx.segment<3>(kErrBa);
  return out;
}

std::string ImuNoise::validate() const {
  auto bad = [](double v) { return !std::isfinite(v) || v <= 0.0; };
  if (bad(gyro_noise_density)) return "gyroscope_noise_density must be finite and > 0";
  if (bad(accel_noise_density)) return "accelerometer_noise_density must be finite and > 0";
  if (bad(gyro_random_walk)) return "gyroscope_random_walk must be finite and > 0";
  if (bad(accel_random_walk)) return "accelerometer_random_walk must be finite and > 0";
  return "";
}

}  // namespace mono_msckf
