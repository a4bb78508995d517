#include "mono_msckf/core/imu/imu_types.h"

#include <cmath>

namespace mono_msckf {

std::string ImuNoise::validate() const {
  auto bad = [](double v) { return !std::isfinite(v) || v <= 0.0; };
  if (bad(gyro_noise_density)) return "gyroscope_noise_density must be finite and > 0";
  if (bad(accel_noise_density)) return "accelerometer_noise_density must be finite and > 0";
  if (bad(gyro_random_walk)) return "gyroscope_random_walk must be finite and > 0";
  if (bad(accel_random_walk)) return "accelerometer_random_walk must be finite and > 0";
  return "";
}

}  // namespace mono_msckf
