// The IMU's white-noise densities as its own samples show them, so that the filter's process noise
// is never far below what the sensor really delivers.
//
// Why: imu/gyroscope_noise_density and imu/accelerometer_noise_density come from a datasheet or an
// Allan plot of the sensor resting on a desk. On a vehicle, rotors and motors shake it: the
// real EuRoC V1_01 stream (../shared/data), in flight, reads 15.7x (accelerometer) and 7.2x (gyro)
// its sensor.yaml densities at 10 ms, and 4-12x while standing with the rotors spinning. A filter
// that propagates with the desk figures believes its IMU over a frame interval far more than it
// should; on the renders with in-flight vibration (scripts/simulate --hard) the ATE was 2x the one
// with the densities raised 10x.
//
// Estimator: non-overlapping averages a(k) of m samples (tau = m dt ~ kMeterTauS), and their second
// differences d(k) = a(k+1) - 2 a(k) + a(k-1). For white noise of density N, var a = N^2 / tau and
// var d = 6 N^2 / tau. Smooth motion cancels to second order: on the renders' flights without
// vibration the estimate reads 1.0x (accelerometer) and 1.1x (gyro) the true density, where the
// same statistic at 50 ms reads 3-6x and 6-20x (the motion). Robust: the median of d^2 over the last
// window_s (a Gaussian d^2 has its median at 0.4549 var), so aggressive moments and a few bad
// samples do not count. Per triad the filter's noise is isotropic: the mean over the three axes of
// N^2 is taken.
//
// What it does not see: sinusoidal vibration counts at 10 ms as broadband noise would (it averages
// out over a frame, so this errs on the side of distrust), and the bias random walk is left to
// the config (it is not measurable over seconds).
//
// Rule: the density in use is the configured one until min_window_s have been measured, and while
// the measurement stays below kRaiseAboveConfigured x the config (the renders without vibration
// read up to 1.2x; following that would change nothing but the chaos of the runs); above, the
// measured one, at most max_factor x the config. It follows the sensor (rotor speed changes the
// vibration); it is a property of the raw samples, not of the filter's residuals, so a fault the
// divergence monitor must see (a gyro scale error, a camera knocked on its mount) does not move it.
// Units: densities in rad/s/sqrt(Hz) and m/s^2/sqrt(Hz), as ImuNoise.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

constexpr double kMeterTauS = 0.01;             // averaging time of the statistic (2 samples at 200 Hz)
constexpr double kRaiseAboveConfigured = 1.5;   // a measured density below this x the config is not used

struct ImuNoiseMeterOptions {
  bool adaptive = true;       // false: the configured densities throughout
  double window_s = 1.0;      // the median is taken over this much of the newest IMU data
  double min_window_s = 1.0;  // measured this long before the densities may be raised
  double max_factor = 30.0;   // never more than this x the configured density

  std::string validate() const;  // every bad value, one per line; empty when valid
};
// Keys under estimator/imu_noise_ (config/option_list.h).
const OptionList<ImuNoiseMeterOptions>& imuNoiseMeterOptionList();

class ImuNoiseMeter {
 public:
  explicit ImuNoiseMeter(const ImuNoiseMeterOptions& options);

  // Samples in time order (the IMU buffer's accepted ones). A step that is not within a factor 1.5
  // of the previous one (a gap, a rate change) starts the statistic's chain again.
  void add(const ImuSample& s);

  // Measured densities (mean over the axes of N^2, square-rooted); false until min_window_s of
  // differences (at the rate the chain started with) are in the window.
  bool measured(double* gyro_density, double* accel_density) const;
  // The densities to propagate with (see Rule above); the random walks are the configured ones.
  ImuNoise inUse(const ImuNoise& configured) const;
  void reset();

 private:
  void restartChain();
  void addAverage(const Vec3& gyro, const Vec3& accel, double tau);
  void recompute() const;

  ImuNoiseMeterOptions options_;
  // The chain: the step it was started with, samples per average, and the running group.
  double last_t_ = 0.0;
  bool have_last_ = false;
  double chain_dt_ = 0.0;
  int per_average_ = 0;
  int in_group_ = 0;
  Vec3 sum_gyro_ = Vec3::Zero(), sum_accel_ = Vec3::Zero();
  double group_t0_ = 0.0;
  int averages_ = 0;  // averages in the chain so far (a difference needs three)
  Vec3 gyro_prev_[2], accel_prev_[2];
  // Window of d^2 tau / 6 per axis (gyro x y z, accel x y z): each one's expectation is N^2.
  struct Entry {
    double v[6];
  };
  std::vector<Entry> ring_;
  std::size_t next_ = 0;
  std::size_t capacity_ = 0;
  std::size_t min_entries_ = 0;  // differences in min_window_s
  std::size_t since_recompute_ = 0;
  mutable bool dirty_ = true;
  mutable double gyro2_ = 0.0, accel2_ = 0.0;  // the medians' results, N^2
  mutable std::vector<double> scratch_;
};

}  // namespace mono_msckf
