// Zero-velocity update: still-frame detection, the update itself, and its chi-square gate.
#include <gtest/gtest.h>

#include "mono_msckf/core/filter/zero_velocity.h"

using namespace mono_msckf;

namespace {
FilterState stateWithVelocity(const Vec3& v, double vel_std) {
  FilterState s;
  s.estimate_extrinsics = false;
  s.imu.v_b_in_w = v;
  s.P = Eigen::MatrixXd::Identity(kImuErrorDim, kImuErrorDim) * 1e-4;
  s.P.block<3, 3>(kErrVel, kErrVel) = Mat3::Identity() * vel_std * vel_std;
  // Position error correlated with velocity error, as after propagation.
  s.P.block<3, 3>(kErrPos, kErrVel) = Mat3::Identity() * 0.5 * vel_std * vel_std;
  s.P.block<3, 3>(kErrVel, kErrPos) = Mat3::Identity() * 0.5 * vel_std * vel_std;
  return s;
}
FeatureFrame frame(double max_disp_px, int tracked) {
  FeatureFrame f;
  f.max_displacement_px = max_disp_px;
  f.num_tracked = tracked;
  return f;
}
}  // namespace

TEST(ZeroVelocity, StillFrameNeedsSmallMotionAndEnoughTracks) {
  ZeroVelocityOptions o;
  EXPECT_TRUE(frameLooksStill(frame(0.1, 100), o));
  EXPECT_FALSE(frameLooksStill(frame(2.0, 100), o));
  EXPECT_FALSE(frameLooksStill(frame(0.1, 5), o));       // too few tracks to judge
  EXPECT_FALSE(frameLooksStill(frame(-1.0, 100), o));    // nothing tracked from the previous frame
  o.enabled = false;
  EXPECT_FALSE(frameLooksStill(frame(0.1, 100), o));
}

TEST(ZeroVelocity, PinsVelocityAndCorrectsCorrelatedPosition) {
  const Chi2Table chi2;
  ZeroVelocityOptions o;
  FilterState s = stateWithVelocity(Vec3(0.03, -0.02, 0.01), 0.05);
  const Vec3 p_before = s.imu.p_b_in_w;
  ASSERT_EQ(zeroVelocityUpdate(o, chi2, &s), ZuptResult::kApplied);
  // Posterior mean = prior * r^2 / (P + r^2): 0.0001 / 0.0026 of the prior velocity.
  EXPECT_LT(s.imu.v_b_in_w.norm(), 0.04 * 0.0375);
  EXPECT_NEAR(s.P(kErrVel, kErrVel), 1.0 / (1.0 / 0.0025 + 1.0 / 1e-4), 1e-9);
  EXPECT_GT((s.imu.p_b_in_w - p_before).norm(), 1e-3);  // moved through the correlation
  EXPECT_LT((s.P - s.P.transpose()).norm(), 1e-15);
}

TEST(ZeroVelocity, GateRefusesWhenTheFilterIsSureItMoves) {
  const Chi2Table chi2;
  ZeroVelocityOptions o;
  FilterState s = stateWithVelocity(Vec3(0.3, 0.0, 0.0), 0.02);  // 0.3 m/s, known to 2 cm/s
  const Eigen::MatrixXd P_before = s.P;
  EXPECT_EQ(zeroVelocityUpdate(o, chi2, &s), ZuptResult::kRejectedByGate);
  EXPECT_EQ(s.imu.v_b_in_w, Vec3(0.3, 0.0, 0.0));
  EXPECT_EQ(s.P, P_before);
}

// Softened (after persist_frames refusals in a row): the update passes with its noise raised so that
// the innovation sits on the gate's threshold; the velocity moves toward zero, not onto it.
TEST(ZeroVelocity, SoftenedUpdateAfterRefusalsMovesTowardZeroAtTheGate) {
  const Chi2Table chi2;
  ZeroVelocityOptions o;
  FilterState s = stateWithVelocity(Vec3(0.04, 0.0, 0.0), 0.001);  // drifted 4 cm/s, "known" to 1 mm/s
  FilterState refused = s;
  ASSERT_EQ(zeroVelocityUpdate(o, chi2, &refused), ZuptResult::kRejectedByGate);
  ASSERT_EQ(zeroVelocityUpdate(o, chi2, &s, /*soften=*/true), ZuptResult::kAppliedSoftened);
  const double sigma2 = 0.04 * 0.04 / chi2(3);  // the raised noise
  const double p = 0.001 * 0.001;
  EXPECT_NEAR(s.imu.v_b_in_w.x(), 0.04 * sigma2 / (p + sigma2), 1e-9);  // the scalar Kalman mean
  EXPECT_LT(s.imu.v_b_in_w.x(), 0.04);
  EXPECT_GT(s.imu.v_b_in_w.x(), 0.0);
  // A velocity the gate accepts is not softened.
  FilterState ok = stateWithVelocity(Vec3(0.003, 0.0, 0.0), 0.01);
  EXPECT_EQ(zeroVelocityUpdate(o, chi2, &ok, true), ZuptResult::kApplied);
}
