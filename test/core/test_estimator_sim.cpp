// Feature-level simulation, end to end through the Estimator facade: 60 s, 150 features/frame.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/state.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

TEST(EstimatorSim, SixtySecondsFinalPositionError) {
  FeatureSimOptions so;
  so.duration_s = 60.0;
  so.seed = 7;
  const SimData d = simulate(so);
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  const SimRunResult r = runEstimatorOnSim(d, eo, /*seed=*/11, /*perturb_initial=*/true);
  std::printf("[sim 60 s] frames %d, final position error %.3f m (path %.1f m, %.2f %%), final yaw error %.3f deg, "
              "max position error %.3f m, rms position error %.3f m, rot NEES %.2f, pos NEES %.2f, "
              "mean features/update %.1f, mean backend %.2f ms\n",
              r.frames, r.final_pos_err_m, r.path_length_m, 100.0 * r.final_pos_err_m / r.path_length_m,
              r.final_yaw_err_deg, r.max_pos_err_m, r.rms_pos_err_m, r.mean_nees_rot, r.mean_nees_pos,
              r.mean_features_used, r.mean_total_ms);
  ASSERT_FALSE(r.diverged) << r.message;
  // Bound: 0.2 m after 60 s (0.5 % of the ~39 m path; measured 0.04 m); yaw error below 1 deg.
  EXPECT_LT(r.final_pos_err_m, 0.2);
  EXPECT_LT(r.rms_pos_err_m, 0.15);
  EXPECT_LT(r.final_yaw_err_deg, 1.0);
}

TEST(EstimatorSim, ExtrinsicsEstimatedFromPerturbedStartOrFixed) {
  FeatureSimOptions so;
  so.duration_s = 30.0;
  so.seed = 21;
  // Roll and pitch of +-0.5 rad at 1.5-1.7 rad/s: the lever arm is observable through the rotation
  // (on the default, gentler motion it barely moves: measured 10.8 -> 13.5 mm).
  so.trajectory.makeAgile();
  const SimData d = simulate(so);
  // Estimated: start 0.45 deg / 32 mm off, inside a 0.01 rad / 3 cm prior; the filter must pull them in.
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  eo.extrinsic_rot_std_rad = 0.01;
  eo.extrinsic_pos_std_m = 0.03;
  eo.extrinsics.q_b_c = (Quaternion::exp(Vec3(0.006, -0.004, 0.003)) * so.extrinsics.q_b_c).normalized();
  eo.extrinsics.p_c_in_b += Vec3(0.024, -0.018, 0.012);
  const double rot0 = angleBetween(eo.extrinsics.q_b_c, so.extrinsics.q_b_c);
  const double pos0 = (eo.extrinsics.p_c_in_b - so.extrinsics.p_c_in_b).norm();
  Estimator est(eo);
  SimRunResult r = runEstimatorOnSim(d, eo, 3, false);
  ASSERT_FALSE(r.diverged) << r.message;
  // runEstimatorOnSim builds its own estimator: rerun here to read the final extrinsics.
  {
    std::string w;
    std::size_t i = 0;
    while (d.imu[i].t_s <= d.frames[0].t_s) est.addImu(d.imu[i++], &w);
    Mat15 P0 = Mat15::Zero();
    P0.diagonal() << Vec3::Constant(1e-5), Vec3::Constant(4e-4), Vec3::Constant(2.5e-5),
        Vec3::Constant(eo.static_init.bg_std_rad_s * eo.static_init.bg_std_rad_s), Vec3::Constant(eo.static_init.ba_std_m_s2 * eo.static_init.ba_std_m_s2);
    ImuState x0 = truthAt(d, d.frames[0].t_s);
    x0.bg_rad_s.setZero();
    x0.ba_m_s2.setZero();
    ASSERT_TRUE(est.initialize(x0, P0, &w));
    EstimatorOutput out;
    for (std::size_t f = 1; f < d.frames.size(); ++f) {
      while (i < d.imu.size() && d.imu[i - 1].t_s < d.frames[f].t_s) est.addImu(d.imu[i++], &w);
      ASSERT_TRUE(est.addFeatures(d.frames[f], &out, &w)) << w;
    }
    const double rot1 = angleBetween(out.extrinsics.q_b_c, so.extrinsics.q_b_c);
    const Vec3 dp_ext = so.extrinsics.p_c_in_b - out.extrinsics.p_c_in_b;
    const double pos1 = dp_ext.norm();
    const Mat3 P_ext = est.filterState().P.block<3, 3>(18, 18);
    const double nees_ext = dp_ext.dot(P_ext.ldlt().solve(dp_ext));
    std::printf("[extrinsics] estimated: rotation error %.3f -> %.3f deg, translation error %.1f -> %.1f mm "
                "(std %.1f %.1f %.1f mm, NEES %.2f); final position error %.3f m\n", rot0 * 180 / M_PI,
                rot1 * 180 / M_PI, pos0 * 1e3, pos1 * 1e3, 1e3 * std::sqrt(P_ext(0, 0)), 1e3 * std::sqrt(P_ext(1, 1)),
                1e3 * std::sqrt(P_ext(2, 2)), nees_ext, r.final_pos_err_m);
    // Measured: rotation 0.447 -> 0.011 deg, translation 32.3 -> 2.2 mm (std ~1.1 mm), NEES 3.5.
    EXPECT_LT(rot1, 0.2 * rot0);
    EXPECT_LT(pos1, 0.25 * pos0);
    EXPECT_LT(std::sqrt(P_ext.trace()), 0.25 * std::sqrt(3.0) * eo.extrinsic_pos_std_m);  // the covariance shrank too
    EXPECT_LT(nees_ext, 14.2);  // chi2(3) 99.7 %: the translation estimate is consistent with its covariance
    EXPECT_LT(r.final_pos_err_m, 0.2);
  }
  // Fixed at the true values: not in the state, same accuracy class.
  EstimatorOptions fixed = defaultSimEstimatorOptions(so);
  fixed.estimate_extrinsics = false;
  const SimRunResult rf = runEstimatorOnSim(d, fixed, 3, false);
  std::printf("[extrinsics] fixed (true values): final position error %.3f m, rms %.3f m\n", rf.final_pos_err_m,
              rf.rms_pos_err_m);
  ASSERT_FALSE(rf.diverged) << rf.message;
  EXPECT_LT(rf.final_pos_err_m, 0.2);
}

// 2 % of tracked observations jump by 20 px (about a quarter of the 15-frame tracks is hit). The
// triangulation's reprojection check (max_reprojection_px) would catch most of them before the gate,
// so it is switched off here: the chi-square gate is the only defense. With the gate the outliers
// are rejected and the error stays that of clean data; with the gate effectively off (a huge
// chi2_multiplier) they are used and the error grows.
TEST(EstimatorSim, OutlierObservationsAreGatedOut) {
  // Four seeds: one seed moves the gate's benefit by 2x either way (seed 31 alone: 1.26x with FEJ,
  // 2.35x without; over seeds 31-36 both give 1.85x on the mean).
  const int seeds = 4;
  double rms_gate = 0.0, rms_no_gate = 0.0, final_gate = 0.0;
  for (int k = 0; k < seeds; ++k) {
    FeatureSimOptions so;
    so.duration_s = 30.0;
    so.seed = 31 + k;
    so.outlier_prob = 0.02;
    so.outlier_px = 20.0;
    const SimData d = simulate(so);
    FeatureSimOptions clean_so = so;
    clean_so.outlier_prob = 0.0;
    const SimData clean = simulate(clean_so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.triangulation.max_reprojection_px = 1000.0;
    // The test isolates the gate, so the divergence monitor is off. With the triangulation check off, a
    // quarter of the tracks carries an outlier, and the monitor's NIS over the gate-tested features
    // (rejected ones included) reached 4.7 per dof and reset the run. With the default triangulation
    // check the same outliers do not trip it (test_health_monitor, "2 % outliers of 20 px": peak NIS
    // 1.11 per dof).
    eo.health_monitor.enabled = false;
    // For the same reason the image noise stays as configured: filter/pixel_noise.h counts a feature
    // at most at its gate, and with the gate off (multiplier 1e9) nothing is capped, so the outliers
    // would raise the noise of the no-gate run and the comparison would no longer be of the gate alone.
    eo.pixel_noise.adaptive = false;
    EstimatorOptions no_gate = eo;
    no_gate.chi2_multiplier = 1e9;
    const SimRunResult r = runEstimatorOnSim(d, eo, 5, true);
    const SimRunResult rn = runEstimatorOnSim(d, no_gate, 5, true);
    const SimRunResult rc = runEstimatorOnSim(clean, eo, 5, true);
    auto print = [&](const char* name, const SimRunResult& x) {
      std::printf("[outliers] seed %d %-26s final position error %.3f m, rms %.3f m, max %.3f m; per frame %.2f "
                  "candidates, %.2f rejected by triangulation, %.2f by the gate, %.2f used; NEES rot %.2f pos %.2f\n",
                  so.seed, name, x.final_pos_err_m, x.rms_pos_err_m, x.max_pos_err_m, x.mean_candidates,
                  x.mean_rejected_tri, x.mean_rejected_gate, x.mean_features_used, x.mean_nees_rot, x.mean_nees_pos);
    };
    print("clean data, gate on:", rc);
    print("2 % x 20 px, gate on:", r);
    print("2 % x 20 px, gate off:", rn);
    ASSERT_FALSE(r.diverged) << r.message;
    ASSERT_FALSE(rn.diverged) << rn.message;
    ASSERT_FALSE(rc.diverged) << rc.message;
    // Measured (seed 31): gate rejections per frame 1.58 with outliers against 0.42 on clean data (the
    // 5 % a 95 % gate rejects); without the gate none, 8.7 instead of 7.1 features used.
    EXPECT_GT(r.mean_rejected_gate, rc.mean_rejected_gate + 0.7);
    EXPECT_EQ(rn.mean_rejected_gate, 0.0);
    EXPECT_GT(rn.mean_features_used, r.mean_features_used + 1.0);
    rms_gate += r.rms_pos_err_m / seeds;
    rms_no_gate += rn.rms_pos_err_m / seeds;
    final_gate += r.final_pos_err_m / seeds;
  }
  std::printf("[outliers] mean of %d seeds: rms %.4f m with the gate, %.4f m without (%.2fx)\n", seeds, rms_gate,
              rms_no_gate, rms_no_gate / rms_gate);
  EXPECT_GT(rms_no_gate, 1.5 * rms_gate);
  EXPECT_LT(rms_gate, 0.05);
  EXPECT_LT(final_gate, 0.1);
}
