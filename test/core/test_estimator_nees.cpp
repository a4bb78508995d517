// Monte-Carlo consistency of the filter on the feature-level simulation: >= 20 runs, each with
// its own landmarks, IMU noise, bias walk, pixel noise and initial error drawn from the initial
// covariance. Average NEES (3 dof) of orientation and position must lie in [1, 6].
#include <cstdio>

#include <gtest/gtest.h>

#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

TEST(EstimatorNees, MonteCarloTwentyRuns) {
  const int runs = 20;
  double sum_r = 0.0, sum_p = 0.0, sum_err = 0.0;
  int diverged = 0;
  for (int k = 0; k < runs; ++k) {
    FeatureSimOptions so;
    so.duration_s = 20.0;          // shorter runs keep the binary under a minute
    so.features_per_frame = 80;
    so.seed = 100 + k;
    const SimData d = simulate(so);
    const SimRunResult r = runEstimatorOnSim(d, defaultSimEstimatorOptions(so), 1000 + k, true);
    if (r.diverged) ++diverged;
    std::printf("[nees] run %2d: rot NEES %.2f  pos NEES %.2f  final pos err %.3f m  final rot err %.3f deg\n", k,
                r.mean_nees_rot, r.mean_nees_pos, r.final_pos_err_m, r.final_rot_err_deg);
    sum_r += r.mean_nees_rot;
    sum_p += r.mean_nees_pos;
    sum_err += r.final_pos_err_m;
  }
  const double nees_r = sum_r / runs, nees_p = sum_p / runs;
  std::printf("[nees] %d runs x 20 s: average orientation NEES %.2f, position NEES %.2f (3 dof, ideal 3), "
              "mean final position error %.3f m\n", runs, nees_r, nees_p, sum_err / runs);
  EXPECT_EQ(diverged, 0);
  EXPECT_GE(nees_r, 1.0);
  EXPECT_LE(nees_r, 6.0);
  EXPECT_GE(nees_p, 1.0);
  EXPECT_LE(nees_p, 6.0);
}

// First-estimate Jacobians (option use_fej): same consistency check on fewer runs. Measured over
// 6 x 60 s runs: orientation NEES by thirds 3.90/4.81/4.25 without FEJ, 3.90/4.61/4.08 with, so
// FEJ stays off by default (no measurable need); this keeps the option working.
TEST(EstimatorNees, MonteCarloWithFej) {
  const int runs = 5;
  double sum_r = 0.0, sum_p = 0.0;
  for (int k = 0; k < runs; ++k) {
    FeatureSimOptions so;
    so.duration_s = 20.0;
    so.features_per_frame = 80;
    so.seed = 200 + k;
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.use_fej = true;
    const SimRunResult r = runEstimatorOnSim(d, eo, 2000 + k, true);
    ASSERT_FALSE(r.diverged) << r.message;
    sum_r += r.mean_nees_rot / runs;
    sum_p += r.mean_nees_pos / runs;
  }
  std::printf("[nees fej] %d runs x 20 s with FEJ: average orientation NEES %.2f, position NEES %.2f\n", runs, sum_r, sum_p);
  EXPECT_GE(sum_r, 1.0);
  EXPECT_LE(sum_r, 6.0);
  EXPECT_GE(sum_p, 1.0);
  EXPECT_LE(sum_p, 6.0);
}
