// Feature-level simulation, end to end through the Estimator facade: 60 s, 150 features/frame.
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
