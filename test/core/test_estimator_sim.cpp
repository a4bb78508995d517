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
  const SimData d = simulate(so);
  // Estimated: start 0.5 deg / 1 cm off (inside the prior), the filter must pull them in.
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  eo.extrinsic_rot_std_rad = 0.01;
  eo.extrinsic_pos_std_m = 0.01;
  eo.extrinsics.q_b_c = (Quaternion::exp(Vec3(0.006, -0.004, 0.003)) * so.extrinsics.q_b_c).normalized();
  eo.extrinsics.p_c_in_b += Vec3(0.008, -0.006, 0.004);
  const double rot0 = angleBetween(eo.extrinsics.q_b_c, so.extrinsics.q_b_c);
  const double pos0 = (eo.extrinsics.p_c_in_b - so.extrinsics.p_c_in_b).norm();
  Estimator est(eo);
  SimRunResult r = runEstimatorOnSim(d, eo, 3, false);
  // runEstimatorOnSim builds its own estimator: rerun here to read the final extrinsics.
  {
    std::string w;
    std::size_t i = 0;
    while (d.imu[i].t_s <= d.frames[0].t_s) est.addImu(d.imu[i++], &w);
    Mat15 P0 = Mat15::Zero();
    P0.diagonal() << Vec3::Constant(1e-5), Vec3::Constant(4e-4), Vec3::Constant(2.5e-5),
        Vec3::Constant(eo.init_bg_std_rad_s * eo.init_bg_std_rad_s), Vec3::Constant(eo.init_ba_std_m_s2 * eo.init_ba_std_m_s2);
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
                "(std %.1f %.1f %.1f mm, NEES %.2f: the lever arm is weakly observable on this motion); "
                "final position error %.3f m\n", rot0 * 180 / M_PI, rot1 * 180 / M_PI, pos0 * 1e3, pos1 * 1e3,
                1e3 * std::sqrt(P_ext(0, 0)), 1e3 * std::sqrt(P_ext(1, 1)), 1e3 * std::sqrt(P_ext(2, 2)), nees_ext,
                r.final_pos_err_m);
    EXPECT_LT(rot1, 0.5 * rot0);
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

TEST(EstimatorSim, OutlierObservationsAreGatedOut) {
  FeatureSimOptions so;
  so.duration_s = 30.0;
  so.seed = 31;
  so.outlier_prob = 0.02;  // 2 % of tracked observations jump by 20 px: ~25 % of 15-frame tracks hit
  const SimData d = simulate(so);
  const SimRunResult r = runEstimatorOnSim(d, defaultSimEstimatorOptions(so), 5, true);
  std::printf("[outliers] 2 %% of observations off by 20 px: final position error %.3f m, rms %.3f m, per frame "
              "%.1f candidates, %.1f rejected by triangulation, %.1f by the gate, %.1f used; NEES rot %.2f pos %.2f\n",
              r.final_pos_err_m, r.rms_pos_err_m, r.mean_candidates, r.mean_rejected_tri, r.mean_rejected_gate,
              r.mean_features_used, r.mean_nees_rot, r.mean_nees_pos);
  ASSERT_FALSE(r.diverged) << r.message;
  EXPECT_GT(r.mean_rejected_gate + r.mean_rejected_tri, 0.5);
  EXPECT_LT(r.final_pos_err_m, 0.2);
}
