// Online camera-IMU time offset t_d (filter/state.h, filter/augment.h): the augmentation Jacobian
// against a numerical derivative of the trajectory, and recovery of a camera that is not
// hardware-synchronized on the feature-level simulator.
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/augment.h"
#include "mono_msckf/core/filter/state.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"
#include "support/trajectory.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {

// A state at time t of the sinusoid trajectory, with extrinsics and t_d estimated and a random
// positive definite covariance (so that every cross term of J P J^T is exercised).
FilterState stateOnTrajectory(const SinusoidTrajectory& traj, double t, std::mt19937* rng) {
  const TrajectorySample ts = traj.at(t);
  FilterState s;
  s.estimate_extrinsics = true;
  s.estimate_time_offset = true;
  s.time_offset_s = 0.004;
  s.imu.t_s = t;
  s.imu.q_w_b = ts.q_w_b;
  s.imu.v_b_in_w = ts.v_b_in_w;
  s.imu.p_b_in_w = ts.p_b_in_w;
  std::normal_distribution<double> N(0.0, 1.0);
  const int n = s.cloneStart();
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = N(*rng);
  const Eigen::MatrixXd M = A * A.transpose() / n + Eigen::MatrixXd::Identity(n, n) * 1e-3;
  s.P = 0.5 * (M + M.transpose());  // exactly symmetric
  return s;
}

// Clone error [dtheta (world), dp] of the pose at t + h relative to the pose at t, divided by h.
Eigen::Matrix<double, 6, 1> numericPoseRate(const SinusoidTrajectory& traj, double t, double h) {
  const TrajectorySample a = traj.at(t - h), b = traj.at(t + h);
  Eigen::Matrix<double, 6, 1> d;
  d << (b.q_w_b * a.q_w_b.inverse()).log() / (2.0 * h), (b.p_b_in_w - a.p_b_in_w) / (2.0 * h);
  return d;
}

struct OffsetRun {
  double rms_m = 0.0;
  double final_td_s = 0.0, final_td_std_s = 0.0;
  double td_at_20s = 0.0;
  bool diverged = false;
  std::string message;
};

// agile: roll and pitch of +-0.5 rad at 1.5-1.7 rad/s (EuRoC "medium"-like); t_d is observed through
// the pose rate, and on the default, gentler motion its std after 25 s is ~0.65 ms.
OffsetRun runWithDelay(double stamp_delay_s, bool estimate, unsigned seed, double duration_s, bool agile = false) {
  FeatureSimOptions so;
  if (agile) so.trajectory.makeAgile();
  so.duration_s = duration_s;
  so.seed = seed;
  so.image_stamp_delay_s = stamp_delay_s;
  so.cam_time_offset_s += 0.02;  // the first frame's stamp stays inside the IMU data when stamps are early
  const SimData d = simulate(so);
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  eo.estimate_time_offset = estimate;
  const SimRunResult r = runEstimatorOnSim(d, eo, seed + 100, /*perturb_initial=*/true);
  OffsetRun o;
  o.diverged = r.diverged;
  o.message = r.message;
  o.rms_m = r.rms_pos_err_m;
  o.final_td_s = r.final_time_offset_s;
  o.final_td_std_s = r.final_time_offset_std_s;
  const std::size_t k20 = static_cast<std::size_t>(20.0 * so.cam_rate_hz) - 2;  // frame 0 initializes
  o.td_at_20s = k20 < r.time_offset_s.size() ? r.time_offset_s[k20] : r.final_time_offset_s;
  return o;
}

}  // namespace

TEST(TimeOffset, CloneInheritsThePoseRateAsItsTimeOffsetJacobian) {
  SinusoidTrajectoryParams params;
  const SinusoidTrajectory traj(params);
  std::mt19937 rng(5);
  for (double t : {2.0, 7.3, 11.9}) {
    FilterState s = stateOnTrajectory(traj, t, &rng);
    const TrajectorySample ts = traj.at(t);
    const Vec3 bg(0.01, -0.02, 0.03);
    s.imu.bg_rad_s = bg;
    const Vec3 omega_b = ts.w_in_b;  // bias-corrected rate = the true rate
    const Eigen::MatrixXd P0 = s.P;
    const int n = s.dim(), itd = s.timeOffsetIndex();
    augmentClone(1, &s, omega_b);
    ASSERT_EQ(s.dim(), n + 6);
    // The Jacobian of the clone pose w.r.t. t_d, read back from the covariance it produced:
    // P(clone, t_d) = J_imu P(imu, t_d) + J_td P(t_d, t_d), so J_td = (P(clone,td) - J_imu P(imu,td)) / P(td,td).
    Eigen::Matrix<double, 6, 1> from_imu;
    from_imu << P0.block<3, 1>(kErrTheta, itd), P0.block<3, 1>(kErrPos, itd);
    const Eigen::Matrix<double, 6, 1> J_td = (s.P.block<6, 1>(n, itd) - from_imu) / P0(itd, itd);
    const Eigen::Matrix<double, 6, 1> numeric = numericPoseRate(traj, t, 1e-5);
    EXPECT_LT((J_td - numeric).norm(), 1e-6 * (1.0 + numeric.norm())) << "t " << t << "\nanalytic " << J_td.transpose()
                                                                       << "\nnumeric  " << numeric.transpose();
    // The clone block is J P J^T with the explicit J.
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, n);
    J.block<3, 3>(0, kErrTheta).setIdentity();
    J.block<3, 3>(3, kErrPos).setIdentity();
    J.col(itd) = numeric;
    const Eigen::MatrixXd expected = J * P0 * J.transpose();
    EXPECT_LT((s.P.block(n, n, 6, 6) - expected).norm(), 1e-6 * expected.norm());
    EXPECT_LT((s.P.block(n, 0, 6, n) - J * P0).norm(), 1e-6 * (J * P0).norm());
    EXPECT_EQ(s.P, s.P.transpose());
  }
}

TEST(TimeOffset, FixedTimeOffsetAddsNoColumnAndNoCorrelation) {
  FilterState s;
  s.estimate_extrinsics = true;
  s.estimate_time_offset = false;
  s.imu.v_b_in_w = Vec3(1.0, 2.0, 3.0);
  s.P = Eigen::MatrixXd::Identity(s.cloneStart(), s.cloneStart());
  EXPECT_EQ(s.cloneStart(), kImuErrorDim + 6);
  augmentClone(1, &s, Vec3(0.5, 0.5, 0.5));
  // Without t_d the clone is exactly the IMU pose: its block equals the IMU's theta/p blocks.
  const Mat3 clone_theta = s.P.block<3, 3>(21, 21), clone_p = s.P.block<3, 3>(24, 24);
  EXPECT_EQ(clone_theta, Mat3(s.P.block<3, 3>(kErrTheta, kErrTheta)));
  EXPECT_EQ(clone_p, Mat3(s.P.block<3, 3>(kErrPos, kErrPos)));
}

// A camera whose stamps are 5 ms late (true t_d = -5 ms) and one whose stamps are 10 ms early
// (t_d = +10 ms): recovered to 0.5 ms within 20 s of agile motion, consistent with its std, 3 seeds.
TEST(TimeOffset, RecoversFiveAndMinusTenMillisecondsWithin20Seconds) {
  for (double delay : {0.005, -0.010}) {
    const double truth = -delay;
    for (unsigned seed : {1u, 2u, 3u}) {
      const OffsetRun r = runWithDelay(delay, true, seed, 25.0, /*agile=*/true);
      std::printf("[t_d] stamps %+.1f ms late, seed %u: t_d at 20 s %+.3f ms, at 25 s %+.3f ms (std %.3f ms), "
                  "truth %+.1f ms; rms position error %.4f m\n",
                  1e3 * delay, seed, 1e3 * r.td_at_20s, 1e3 * r.final_td_s, 1e3 * r.final_td_std_s, 1e3 * truth, r.rms_m);
      ASSERT_FALSE(r.diverged) << r.message;
      EXPECT_NEAR(r.td_at_20s, truth, 0.5e-3);
      EXPECT_NEAR(r.final_td_s, truth, 0.5e-3);
      EXPECT_LT(std::fabs(r.final_td_s - truth), 3.5 * r.final_td_std_s);  // consistent with its std
      EXPECT_LT(r.final_td_std_s, 0.5e-3);                                  // and the std shrank from 10 ms
    }
  }
}

// Accuracy: with a 5 ms offset and t_d estimated, within 1.2x of a synchronized camera (mean of 3
// seeds); with t_d fixed the same offset costs clearly more (the test can tell the two apart).
TEST(TimeOffset, FiveMillisecondOffsetCostsLittleAccuracyWhenEstimated) {
  double sync = 0.0, est = 0.0, fixed = 0.0, sync_fixed = 0.0;
  const unsigned seeds[] = {1u, 2u, 3u};
  for (unsigned seed : seeds) {
    const OffsetRun a = runWithDelay(0.0, true, seed, 40.0);
    const OffsetRun b = runWithDelay(0.005, true, seed, 40.0);
    const OffsetRun c = runWithDelay(0.005, false, seed, 40.0);
    const OffsetRun z = runWithDelay(0.0, false, seed, 40.0);
    ASSERT_FALSE(a.diverged || b.diverged || z.diverged);
    std::printf("[t_d accuracy] seed %u: rms synchronized %.4f m (t_d fixed: %.4f m, estimate %+.3f ms), 5 ms late "
                "estimated %.4f m, 5 ms late fixed %.4f m%s\n",
                seed, a.rms_m, z.rms_m, 1e3 * a.final_td_s, b.rms_m, c.rms_m, c.diverged ? " (diverged)" : "");
    sync += a.rms_m / 3.0;
    est += b.rms_m / 3.0;
    sync_fixed += z.rms_m / 3.0;
    fixed += (c.diverged ? 1.0 : c.rms_m) / 3.0;
    // On a synchronized camera the estimate stays near 0 (within 3 std: this motion observes it weakly).
    EXPECT_LT(std::fabs(a.final_td_s), 3.0 * a.final_td_std_s);
  }
  std::printf("[t_d accuracy] mean of 3 seeds: synchronized %.4f m (t_d fixed %.4f m), 5 ms late: estimated %.4f m "
              "(%.2fx), fixed %.4f m (%.2fx)\n",
              sync, sync_fixed, est, est / sync, fixed, fixed / sync);
  EXPECT_LT(est, 1.2 * sync);
  EXPECT_LT(sync, 1.1 * sync_fixed);  // estimating t_d costs nothing when there is no offset
  EXPECT_GT(fixed, 1.5 * est);
}

// An implausible estimate is reset to the configured value (0) with a warning; the filter runs on.
TEST(TimeOffset, ImplausibleEstimateIsResetWithAWarning) {
  FeatureSimOptions so;
  so.duration_s = 8.0;
  so.seed = 4;
  so.image_stamp_delay_s = -0.02;  // true t_d = +20 ms
  so.cam_time_offset_s += 0.02;    // the first frame's stamp stays inside the IMU data
  const SimData d = simulate(so);
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  eo.max_time_offset_s = 0.012;    // tighter than the truth: the estimate must cross it
  eo.time_offset_std_s = 0.03;
  const SimRunResult r = runEstimatorOnSim(d, eo, 9, false);
  ASSERT_FALSE(r.diverged) << r.message;
  double max_abs = 0.0;
  for (double td : r.time_offset_s) max_abs = std::max(max_abs, std::fabs(td));
  std::printf("[t_d reset] max |t_d| after each frame %.3f ms (limit %.1f ms), rms position error %.3f m\n", 1e3 * max_abs,
              1e3 * eo.max_time_offset_s, r.rms_pos_err_m);
  EXPECT_LE(max_abs, eo.max_time_offset_s);
  // It did try to go there (else the test shows nothing): the estimate was reset at least once.
  EXPECT_GT(r.time_offset_resets, 0);
}
