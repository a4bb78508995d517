// The IMU's white-noise densities as its own samples show them, so that the filter's process noise
// is never far below what the sensor really delivers.
//
// Why: imu/gyroscope_noise_density and imu/accelerometer_noise_density come from a datasheet or an
// Allan plot of the sensor resting on a desk. On a vehicle, rotors and motors shake it: the real
// EuRoC V1_01 stream (../shared/data) reads 5.3x (accelerometer) and 5.4x (gyro) its sensor.yaml
// densities standing with the rotors spinning, 15.8x and 7.2x in flight (test_imu_noise_meter). A
// filter that propagates with the desk figures believes its IMU over a frame interval far more than
// it should: on the renders with in-flight vibration (scripts/simulate --hard ...) its NEES was
// 30 / 33 (orientation / position) and its ATE 2x the one with this meter (README, "IMU noise").
//
// Estimator, at two averaging times tau = m dt: the means a(k) of the last m samples and their
// overlapping second differences d(k) = a(k) - 2 a(k-m) + a(k-2m) (one per sample, from prefix
// sums). For white noise of density N, var a = N^2 / tau and var d = 6 N^2 / tau. Robust: the
// median of d^2 over the last window_s (a Gaussian d^2 has its median at 0.4549 var), so aggressive
// moments and a few bad samples do not count. Per triad the filter's noise is isotropic: the mean
// over the three axes of N^2 is taken. The two times:
//  * kFrameTauS (50 ms, a frame interval): what the filter integrates between two updates.
//    Vibration that averages out within a frame (rotor harmonics) counts little here, but the
//    vehicle's own motion leaks in: the renders' flights without vibration read 3-6x
//    (accelerometer) and 6-20x (gyro) the true density.
//  * kShortTauS (10 ms): smooth motion cancels to second order (the same flights read 1.0x and
//    1.1x), but every vibration counts in full.
// Both over-read, each for its own reason, so the smaller one is taken. Standing with the rotors
// spinning (no motion) the 50 ms figure is the smaller; in flight mostly the 10 ms one.
//
// What it does not see: the bias random walk is left to the config (it is not measurable over
// seconds).
//
// Rule: the density in use is the configured one until min_window_s have been measured, and while
// the measurement stays below kRaiseAboveConfigured x the config (the renders without vibration
// read up to 1.2x; following that would change nothing but the chaos of the runs); above, the
// measured one, at most max_factor x the config. It follows the sensor within window_s (1 s):
// vibration changes with rotor speed, and it stops at landing or when the motors are cut. Over 3 s
// or 10 s the vibration of a still start outlived the take-off in the estimate, and the filter
// flew its first seconds with a noisy IMU's Q on a quiet one (the renders whose vibration stops at
// take-off, 60 s ATE with the 10 ms reading alone: +4 % / +8 %, over 1 s -1 %). The 1 s median
// scatters by ~5-7 % in density.
// It is a property of the raw samples, not of the filter's residuals, so a fault the divergence
// monitor must see (a gyro scale error, a camera knocked on its mount) does not move it.
// Units: densities in rad/s/sqrt(Hz) and m/s^2/sqrt(Hz), as ImuNoise.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

constexpr double kShortTauS = 0.01;            // the scale motion cannot leak into (2 samples at 200 Hz)
constexpr double kFrameTauS = 0.05;            // a frame interval at 20 Hz: what the filter integrates over
constexpr double kRaiseAboveConfigured = 1.5;  // a measured density below this x the config is not used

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

  // Measured densities (the smaller of the two scales' readings; each the mean over the axes of
  // N^2, square-rooted); false until min_window_s of differences are in the window.
  bool measured(double* gyro_density, double* accel_density) const;
  // The same at one averaging time (kShortTauS or kFrameTauS), for the tests and the README.
  bool measuredAt(double tau_s, double* gyro_density, double* accel_density) const;
  // The densities to propagate with (see Rule above); the random walks are the configured ones.
  ImuNoise inUse(const ImuNoise& configured) const;
  void reset();

 private:
  using Vec6 = Eigen::Matrix<double, 6, 1>;  // gyro x y z, accel x y z
  // One averaging time tau = m dt: overlapping second differences of m-sample means, from a ring
  // of the last 3m + 1 prefix sums; the window holds d^2 tau / 6 per axis (expectation N^2).
  struct Scale {
    double tau_s = 0.0;
    int m = 0;
    std::vector<Vec6> prefix;  // 3m + 1 prefix sums, ring
    Vec6 sum = Vec6::Zero();
    std::size_t samples = 0;   // in the chain
    std::vector<Vec6> window;  // ring
    std::size_t next = 0;
    mutable bool dirty = true;
    mutable double gyro2 = 0.0, accel2 = 0.0;  // the medians' mean over the axes, N^2
  };
  void restartChain();
  void addToScale(const Vec6& x, Scale* sc);
  bool scaleReady(const Scale& sc) const;
  void recompute(const Scale& sc) const;

  ImuNoiseMeterOptions options_;
  double last_t_ = 0.0;
  bool have_last_ = false;
  double chain_dt_ = 0.0;  // the step the chain started with (0: none yet)
  std::size_t capacity_ = 0;     // differences in window_s
  std::size_t min_entries_ = 0;  // differences in min_window_s
  std::size_t since_recompute_ = 0;
  Scale scales_[2];  // kShortTauS, kFrameTauS
  mutable std::vector<double> scratch_;
};

}  // namespace mono_msckf
