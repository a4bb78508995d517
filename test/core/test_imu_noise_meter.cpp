// The IMU noise meter (imu/imu_noise_meter.h): white noise of a known density read back under
// strong smooth motion, the configured densities kept for a quiet IMU and before min_window_s, a
// gap and wild samples that do not move it, the cap, the propagator taking the densities, and the
// real EuRoC V1_01 IMU (rotors spinning on the floor, then in flight) far above its sensor.yaml.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/imu/imu_noise_meter.h"
#include "mono_msckf/core/imu/propagator.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

constexpr double kRate = 200.0;
constexpr double kPi = 3.14159265358979323846;

// A vehicle swinging (1 rad/s and 4 m/s^2 peaks at 0.7 Hz, about what the renders of EuRoC's
// flights ask; `hard` doubles the swing and adds 3 Hz components of 0.5 rad/s and 1 m/s^2) with
// white noise of the given densities, sample k at time t0 + k / rate.
ImuSample sample(int k, double gyro_density, double accel_density, std::mt19937* rng, double t0 = 0.0,
                 bool hard = false) {
  std::normal_distribution<double> N(0.0, 1.0);
  const double t = t0 + k / kRate;
  ImuSample s;
  s.t_s = t;
  for (int i = 0; i < 3; ++i) {
    const double ph = 1.3 * i;
    const double h = hard ? 1.0 : 0.0;
    s.gyro_rad_s[i] = (1.0 + h) * std::sin(2 * kPi * 0.7 * t + ph) + 0.5 * h * std::sin(2 * kPi * 3.0 * t + ph) +
                      N(*rng) * gyro_density * std::sqrt(kRate);
    s.accel_m_s2[i] = (i == 2 ? 9.81 : 0.0) + (4.0 + 4.0 * h) * std::cos(2 * kPi * 0.7 * t + ph) +
                      h * std::sin(2 * kPi * 3.0 * t + ph) + N(*rng) * accel_density * std::sqrt(kRate);
  }
  return s;
}

// A 10 s window: the tests of what the statistic reads want its scatter small (the 1 s default
// scatters by ~7 %, WindowOfOneSecondScatters below).
ImuNoiseMeterOptions longWindow() {
  ImuNoiseMeterOptions o;
  o.window_s = 10.0;
  return o;
}

ImuNoise configured() {
  ImuNoise n;  // the ADIS16448's: gyro 1.6968e-4, accel 2.0e-3
  return n;
}

// A meter fed `seconds` of the swinging vehicle with noise `factor` x the configured densities.
ImuNoiseMeter fedMeter(const ImuNoiseMeterOptions& o, double factor, double seconds, unsigned seed) {
  std::mt19937 rng(seed);
  ImuNoiseMeter m(o);
  const double g = factor * configured().gyro_noise_density, a = factor * configured().accel_noise_density;
  for (int k = 0; k < static_cast<int>(seconds * kRate); ++k) m.add(sample(k, g, a, &rng));
  return m;
}

}  // namespace

TEST(ImuNoiseMeter, ReadsTheWhiteNoiseDensityThroughStrongMotion) {
  std::mt19937 rng(7);
  ImuNoiseMeter m(longWindow());
  const double g = 10.0 * configured().gyro_noise_density, a = 15.0 * configured().accel_noise_density;
  for (int k = 0; k < 20 * 200; ++k) m.add(sample(k, g, a, &rng, 0.0, true));
  double gm = 0.0, am = 0.0;
  ASSERT_TRUE(m.measured(&gm, &am));
  EXPECT_NEAR(gm / g, 1.0, 0.08);
  EXPECT_NEAR(am / a, 1.0, 0.08);
  const ImuNoise u = m.inUse(configured());
  EXPECT_NEAR(u.gyro_noise_density / g, 1.0, 0.08);
  EXPECT_NEAR(u.accel_noise_density / a, 1.0, 0.08);
  EXPECT_EQ(u.gyro_random_walk, configured().gyro_random_walk);  // the walks stay the config's
  EXPECT_EQ(u.accel_random_walk, configured().accel_random_walk);
}

TEST(ImuNoiseMeter, AQuietImuKeepsTheConfiguredDensities) {
  std::mt19937 rng(8);
  ImuNoiseMeter m(longWindow());
  const ImuNoise c = configured();
  for (int k = 0; k < 20 * 200; ++k) m.add(sample(k, c.gyro_noise_density, c.accel_noise_density, &rng));
  double gm = 0.0, am = 0.0;
  ASSERT_TRUE(m.measured(&gm, &am));
  // The motion leaks little into the statistic: the true density is read within 15 %.
  EXPECT_NEAR(gm / c.gyro_noise_density, 1.0, 0.15);
  EXPECT_NEAR(am / c.accel_noise_density, 1.0, 0.15);
  const ImuNoise u = m.inUse(c);
  EXPECT_EQ(u.gyro_noise_density, c.gyro_noise_density);
  EXPECT_EQ(u.accel_noise_density, c.accel_noise_density);
}

TEST(ImuNoiseMeter, NothingBeforeMinWindowNorWhenNotAdaptive) {
  std::mt19937 rng(9);
  ImuNoiseMeterOptions o;
  o.min_window_s = 2.0;
  ImuNoiseMeter m(o);
  const double g = 10.0 * configured().gyro_noise_density, a = 10.0 * configured().accel_noise_density;
  int k = 0;
  double gm, am;
  for (; k < static_cast<int>(1.5 * kRate); ++k) m.add(sample(k, g, a, &rng));
  EXPECT_FALSE(m.measured(&gm, &am));
  EXPECT_EQ(m.inUse(configured()).accel_noise_density, configured().accel_noise_density);
  for (; k < static_cast<int>(2.5 * kRate); ++k) m.add(sample(k, g, a, &rng));
  EXPECT_TRUE(m.measured(&gm, &am));
  EXPECT_GT(m.inUse(configured()).accel_noise_density, 5.0 * configured().accel_noise_density);
  o.adaptive = false;
  ImuNoiseMeter off(o);
  for (int j = 0; j < k; ++j) off.add(sample(j, g, a, &rng));
  EXPECT_EQ(off.inUse(configured()).accel_noise_density, configured().accel_noise_density);
  EXPECT_EQ(off.inUse(configured()).gyro_noise_density, configured().gyro_noise_density);
  m.reset();
  EXPECT_FALSE(m.measured(&gm, &am));
}

TEST(ImuNoiseMeter, GapsAndWildSamplesDoNotMoveIt) {
  std::mt19937 rng(10);
  ImuNoiseMeter m(longWindow());
  const double g = 8.0 * configured().gyro_noise_density, a = 8.0 * configured().accel_noise_density;
  std::uniform_real_distribution<double> U(0.0, 1.0);
  double t0 = 0.0;
  for (int block = 0; block < 10; ++block) {
    for (int k = 0; k < 400; ++k) {
      ImuSample s = sample(k, g, a, &rng, t0);
      // 1 % of the samples are wild (a 3 m/s^2, 0.5 rad/s jolt, 60-150 sigma): each spoils three
      // differences, so the median moves from the 50th to about the 53rd percentile of the clean
      // ones (+8 % in density); a mean of d^2 would read the gyro 2.8x
      if (U(rng) < 0.01) {
        s.accel_m_s2 += Vec3::Constant(3.0);
        s.gyro_rad_s += Vec3::Constant(0.5);
      }
      m.add(s);
    }
    // then a 0.3 s gap across which the readings jump (bias step, another manoeuvre)
    t0 += 400 / kRate + 0.3;
    m.add(sample(0, g, a, &rng, t0 - 1.0 / kRate));  // the first sample after the gap
  }
  double gm = 0.0, am = 0.0;
  ASSERT_TRUE(m.measured(&gm, &am));
  EXPECT_NEAR(gm / g, 1.0, 0.15);
  EXPECT_NEAR(am / a, 1.0, 0.15);
}

// The default window (1 s: 100 differences per axis at 200 Hz) follows a change within a second,
// at the price of scatter: a median of 100 chi-square values scatters by ~23 % in variance, the
// mean of three axes by ~13 %, i.e. ~7 % in density.
TEST(ImuNoiseMeter, WindowOfOneSecondScattersLittleAndFollowsAChange) {
  std::mt19937 rng(12);
  ImuNoiseMeter m{ImuNoiseMeterOptions()};
  const double a = 12.0 * configured().accel_noise_density, g = 5.0 * configured().gyro_noise_density;
  std::vector<double> ratio;
  int k = 0;
  for (; k < 60 * 200; ++k) {
    m.add(sample(k, g, a, &rng));
    if (k >= 200 && k % 50 == 0) ratio.push_back(m.inUse(configured()).accel_noise_density / a);
  }
  std::sort(ratio.begin(), ratio.end());
  const double p05 = ratio[ratio.size() / 20], p50 = ratio[ratio.size() / 2], p95 = ratio[ratio.size() * 19 / 20];
  std::printf("1 s window, accel density read / true: p5 %.3f median %.3f p95 %.3f\n", p05, p50, p95);
  EXPECT_NEAR(p50, 1.0, 0.05);
  EXPECT_GT(p05, 0.8);
  EXPECT_LT(p95, 1.2);
  // The vibration stops (motors off): back to the configured densities within a second.
  for (int j = 0; j < 200; ++j, ++k)
    m.add(sample(k, configured().gyro_noise_density, configured().accel_noise_density, &rng));
  EXPECT_EQ(m.inUse(configured()).accel_noise_density, configured().accel_noise_density);
  EXPECT_EQ(m.inUse(configured()).gyro_noise_density, configured().gyro_noise_density);
}

TEST(ImuNoiseMeter, CappedAtMaxFactor) {
  ImuNoiseMeterOptions o;
  o.max_factor = 5.0;
  const ImuNoise u = fedMeter(o, 20.0, 5.0, 11).inUse(configured());
  EXPECT_DOUBLE_EQ(u.gyro_noise_density, 5.0 * configured().gyro_noise_density);
  EXPECT_DOUBLE_EQ(u.accel_noise_density, 5.0 * configured().accel_noise_density);
}

TEST(ImuNoiseMeter, InvalidOptionsAreNamed) {
  ImuNoiseMeterOptions o;
  o.window_s = 1.0;
  o.min_window_s = 2.0;
  EXPECT_NE(o.validate().find("min_window_s"), std::string::npos);
  o = ImuNoiseMeterOptions();
  o.max_factor = 0.5;
  EXPECT_NE(o.validate().find("max_factor"), std::string::npos);
  EXPECT_TRUE(ImuNoiseMeterOptions().validate().empty());
}

TEST(ImuPropagator, SetNoiseScalesTheProcessNoise) {
  PropagatorOptions o;
  ImuPropagator p(o);
  Mat15 Phi = Mat15::Identity();
  const Mat15 Q1 = p.processNoise(Phi, 0.005);
  ImuNoise n = o.noise;
  n.gyro_noise_density *= 3.0;
  n.accel_noise_density *= 10.0;
  p.setNoise(n);
  const Mat15 Q2 = p.processNoise(Phi, 0.005);
  EXPECT_NEAR(Q2(0, 0) / Q1(0, 0), 9.0, 1e-9);    // rotation rows: gyro density squared
  EXPECT_NEAR(Q2(3, 3) / Q1(3, 3), 100.0, 1e-9);  // velocity rows: accel density squared
  EXPECT_NEAR(Q2(9, 9) / Q1(9, 9), 1.0, 1e-12);   // the bias walks unchanged
  EXPECT_EQ(p.options().noise.accel_noise_density, n.accel_noise_density);
}

// The real ADIS16448 of EuRoC V1_01 (../shared/data: the whole 145 s stream). Its sensor.yaml
// densities are the configured ones; the vibration of the spinning rotors is far above them, and
// more so in flight (the README's IMU-noise section gives the figures).
TEST(ImuNoiseMeter, RealEurocImuVibratesFarAboveItsSensorYaml) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const std::vector<ImuSample> imu = test::loadEurocImu(-1e300, 1e300);
  ASSERT_GT(imu.size(), 20000u);
  const double t0 = imu.front().t_s;
  auto measure = [&](double from_s, double to_s, double* g, double* a) {
    ImuNoiseMeterOptions o;
    o.window_s = to_s - from_s;
    o.min_window_s = o.window_s / 2.0;
    ImuNoiseMeter m(o);
    for (const ImuSample& s : imu)
      if (s.t_s - t0 >= from_s && s.t_s - t0 < to_s) m.add(s);
    ASSERT_TRUE(m.measured(g, a));
    *g /= configured().gyro_noise_density;
    *a /= configured().accel_noise_density;
  };
  double g_still, a_still, g_flight, a_flight;
  measure(0.5, 4.5, &g_still, &a_still);     // standing, rotors spinning
  measure(30.0, 130.0, &g_flight, &a_flight);  // flying
  std::printf("real EuRoC V1_01 IMU / sensor.yaml: standing gyro %.1fx accel %.1fx, flying gyro %.1fx accel %.1fx\n",
              g_still, a_still, g_flight, a_flight);
  EXPECT_GT(a_still, 4.0);
  EXPECT_GT(g_still, 3.0);
  EXPECT_GT(a_flight, 10.0);
  EXPECT_LT(a_flight, 30.0);
  EXPECT_GT(g_flight, 4.0);
  EXPECT_LT(g_flight, 15.0);
  EXPECT_GT(a_flight, a_still);  // flight shakes it more
}
