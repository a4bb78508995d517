// A gap in the IMU stream bridged by one long step: the covariance must own up to the motion that
// was not measured (PropagatorOptions::gap_*_std), or the filter trusts a wrong state afterwards.
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/imu/propagator.h"

using namespace mono_msckf;

namespace {

// Body frame = world frame (no rotation), specific force a(t) = (A sin(2 pi f t), 0, 9.81): the body
// accelerates back and forth along x. Exact velocity: v_x(t) = A (1 - cos(2 pi f t)) / (2 pi f).
constexpr double kA = 1.5, kF = 1.3;
ImuSample sampleAt(double t) {
  ImuSample s;
  s.t_s = t;
  s.accel_m_s2 = Vec3(kA * std::sin(2 * M_PI * kF * t), 0.0, 9.81);
  return s;
}
double trueVx(double t) { return kA * (1.0 - std::cos(2 * M_PI * kF * t)) / (2 * M_PI * kF); }

// Propagates 0 -> 2 s at 200 Hz with the samples in [gap0, gap0 + gap) missing; returns the velocity
// error along x over its standard deviation.
double velocityErrorInSigmas(const PropagatorOptions& o, double gap0, double gap, double* err) {
  ImuPropagator prop(o);
  ImuState x;
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(15, 15) * 1e-8;
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 400; ++k) {
    const double t = k * 0.005;
    if (t > gap0 && t < gap0 + gap) continue;
    samples.push_back(sampleAt(t));
  }
  Mat15 Phi, Q;
  for (std::size_t k = 0; k + 1 < samples.size(); ++k) {
    EXPECT_TRUE(propagated(prop.propagate(samples[k], samples[k + 1], &x, &Phi, &Q)));
    propagateCovariance(Phi, Q, &P);
  }
  *err = x.v_b_in_w.x() - trueVx(x.t_s);
  return std::fabs(*err) / std::sqrt(P(kErrVel, kErrVel));
}

}  // namespace

TEST(ImuGap, BridgedStepCovarianceCoversTheUnmeasuredMotion) {
  for (double gap : {0.1, 0.3, 0.45}) {
    PropagatorOptions with;
    PropagatorOptions without;
    without.gap_gyro_std_rad_s = 0.0;
    without.gap_accel_std_m_s2 = 0.0;
    double e_with = 0.0, e_without = 0.0;
    const double z_with = velocityErrorInSigmas(with, 0.8, gap, &e_with);
    const double z_without = velocityErrorInSigmas(without, 0.8, gap, &e_without);
    std::printf("[figure] IMU gap %.2f s: velocity error %.3f m/s = %.2f sigma with the gap noise, %.1f sigma "
                "without\n",
                gap, e_with, z_with, z_without);
    EXPECT_NEAR(e_with, e_without, 1e-12);  // the nominal state is the same: only the covariance differs
    EXPECT_LT(z_with, 3.0) << "gap " << gap;
    // The inconsistency the gap noise is there for (a 0.1 s stretch of this motion is nearly linear).
    if (gap >= 0.3) {
      EXPECT_GT(z_without, 10.0) << "gap " << gap;
    }
  }
}

TEST(ImuGap, OnlyBridgedStepsGetTheGapNoise) {
  const ImuPropagator prop{PropagatorOptions()};
  Mat15 Phi = Mat15::Identity();
  const Mat15 normal = prop.processNoise(Phi, 0.005);
  const Mat15 bridged = prop.bridgedProcessNoise(Phi, 0.3);
  EXPECT_GT(bridged(kErrVel, kErrVel), 100.0 * prop.processNoise(Phi, 0.3)(kErrVel, kErrVel));
  EXPECT_GT(bridged(kErrTheta, kErrTheta), 100.0 * prop.processNoise(Phi, 0.3)(kErrTheta, kErrTheta));
  // A 5 ms step is propagated with eq. 72 alone.
  ImuState x;
  Mat15 Q;
  prop.propagate(sampleAt(0.0), sampleAt(0.005), &x, &Phi, &Q);
  EXPECT_TRUE(Q.isApprox(prop.processNoise(Phi, 0.005), 1e-12));
  EXPECT_LT(normal(kErrVel, kErrVel), 1e-6);
}
