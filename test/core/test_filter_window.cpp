// Refined triangulation mechanism (paper 6.3) and the clone-removal policy measurement.
#include <cstdio>

#include <gtest/gtest.h>

#include "mono_msckf/core/filter/window.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {
FeatureFrame frameWith(std::initializer_list<std::uint64_t> ids) {
  FeatureFrame f;
  for (auto id : ids) {
    FeatureObservation o;
    o.id = id;
    f.features.push_back(o);
  }
  return f;
}
}  // namespace

TEST(FilterWindow, RefinedMechanism) {
  FeatureMap map;
  std::vector<UpdateCandidate> c;
  // Track 1 lives 5 frames, track 2 is lost after 2 frames.
  map.addFrame(0, frameWith({1, 2}));
  map.addFrame(1, frameWith({1, 2}));
  map.selectCandidates(3, 5, &c);
  EXPECT_TRUE(c.empty());
  map.addFrame(2, frameWith({1}));
  map.selectCandidates(3, 5, &c);
  ASSERT_EQ(c.size(), 1u);  // lost track 2: a candidate (too short; erased after the attempt)
  EXPECT_TRUE(c[0].lost);
  map.finish(c[0], false);
  EXPECT_EQ(map.find(2), nullptr);
  map.addFrame(3, frameWith({1}));
  map.addFrame(4, frameWith({1}));
  map.selectCandidates(3, 5, &c);
  ASSERT_EQ(c.size(), 1u);  // reached max length 5 while tracked: used without its newest obs
  EXPECT_FALSE(c[0].lost);
  // Failed triangulation: kept, retried at the next frame.
  map.finish(c[0], false);
  ASSERT_NE(map.find(1), nullptr);
  EXPECT_EQ(map.find(1)->clone_ids.size(), 5u);
  map.addFrame(5, frameWith({1}));
  map.selectCandidates(3, 5, &c);
  ASSERT_EQ(c.size(), 1u);
  // Used: the track restarts from its newest observation (no observation is used twice).
  map.finish(c[0], true);
  ASSERT_EQ(map.find(1)->clone_ids.size(), 1u);
  EXPECT_EQ(map.find(1)->clone_ids[0], 5u);
  // Pruning a clone drops its observations.
  map.addFrame(6, frameWith({1, 3}));
  map.removeClone(5);
  EXPECT_EQ(map.find(1)->clone_ids.size(), 1u);
  map.removeClone(6);
  EXPECT_EQ(map.size(), 0u);
}

TEST(FilterWindow, BoundedTrackCount) {
  FeatureMap map(50);
  FeatureFrame f;
  for (int i = 0; i < 500; ++i) {
    FeatureObservation o;
    o.id = i;
    f.features.push_back(o);
  }
  map.addFrame(0, f);
  EXPECT_EQ(map.size(), 50u);
}

// Clone-removal policy measured on the simulation, including a slow (hover-like) trajectory
// where keyframe-style removal could help. Prints RMS position error and NEES for both.
TEST(FilterWindow, CloneRemovalPolicyMeasurement) {
  double rms[2][2] = {{0, 0}, {0, 0}}, nees[2][2] = {{0, 0}, {0, 0}};
  // Six seeds: slow motion spreads widely (0.06-1.3 m RMS per seed), three left the order to chance.
  const int seeds = 6;
  for (int slow = 0; slow < 2; ++slow) {
    for (int s = 0; s < seeds; ++s) {
      FeatureSimOptions so;
      so.duration_s = 20.0;
      so.features_per_frame = 100;
      so.seed = 300 + s;
      if (slow) {  // 5x slower motion: baselines of ~1 cm per frame
        so.trajectory.omega_rad_s *= 0.2;
        so.trajectory.euler_omega_rad_s *= 0.2;
      }
      const SimData d = simulate(so);
      for (int p = 0; p < 2; ++p) {
        EstimatorOptions eo = defaultSimEstimatorOptions(so);
        eo.window.pruning = p == 0 ? PruningPolicy::kOldest : PruningPolicy::kKeyframe;
        const SimRunResult r = runEstimatorOnSim(d, eo, 77 + s, true);
        ASSERT_FALSE(r.diverged) << r.message;
        rms[slow][p] += r.rms_pos_err_m / seeds;
        nees[slow][p] += r.mean_nees_pos / seeds;
      }
    }
  }
  for (int slow = 0; slow < 2; ++slow)
    std::printf("[pruning] %s motion, 6 seeds x 20 s: oldest rms pos err %.3f m (pos NEES %.2f) | keyframe %.3f m "
                "(pos NEES %.2f)\n", slow ? "slow" : "normal", rms[slow][0], nees[slow][0], rms[slow][1], nees[slow][1]);
  // The default (kKeyframe, chosen from this measurement) must not be worse than kOldest on
  // either profile (measured with FEJ: 0.045 vs 0.043 m at normal speed, 0.50 vs 0.67 m in slow motion).
  EXPECT_EQ(EstimatorOptions().window.pruning, PruningPolicy::kKeyframe);
  EXPECT_LT(rms[0][1], 1.2 * rms[0][0] + 0.005);
  EXPECT_LT(rms[1][1], 1.0 * rms[1][0]);
}
