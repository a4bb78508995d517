// The image noise in use (filter/pixel_noise.h): NIS matching on residuals of a known noise, never
// below the configured value, the cap against wrong matches, a heavy-tailed mix, the start and the
// clamp; then on the feature-level simulator, a filter configured with too small a noise.
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/chi2.h"
#include "mono_msckf/core/filter/pixel_noise.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {

constexpr double kFocal = 460.0;
constexpr int kRows = 35;  // a track of 19 observations after the nullspace projection

double sq(double px) { return std::pow(px / kFocal, 2); }

// A feature whose rows have white noise true_px, judged by a filter that uses used_px (the state's
// own uncertainty negligible): gamma = r'r / sigma_used^2, counted at most at its gate as the
// estimator counts it.
void feed(double true_px, double used_px, std::mt19937* rng, PixelNoiseAdapter* a) {
  static const Chi2Table chi2(0.95, 100);
  std::normal_distribution<double> N(0.0, 1.0);
  double r2 = 0.0;
  for (int i = 0; i < kRows; ++i) r2 += std::pow(N(*rng) * true_px / kFocal, 2);
  a->addFeature(r2 / sq(used_px), kRows, sq(used_px), chi2(kRows));
}

PixelNoiseOptions options() {
  PixelNoiseOptions o;
  o.window_features = 400;
  o.min_features = 100;  // the tests feed in hundreds
  o.max_px = 3.0;
  return o;
}

}  // namespace

TEST(PixelNoise, RaisesTooSmallANoiseToTheTrueOne) {
  std::mt19937 rng(1);
  PixelNoiseAdapter a(options(), sq(0.3), kFocal);
  for (int i = 0; i < 400; ++i) feed(1.0, 0.3, &rng, &a);
  a.update();
  EXPECT_NEAR(a.sigmaPx(), 1.0, 0.05);
  EXPECT_NEAR(a.nisPerRowAt(a.sigma2()), 1.0, 0.01);
}

TEST(PixelNoise, NeverGoesBelowTheConfiguredNoise) {
  std::mt19937 rng(2);
  PixelNoiseAdapter a(options(), sq(1.0), kFocal);
  for (int i = 0; i < 400; ++i) feed(0.2, 1.0, &rng, &a);
  a.update();
  EXPECT_DOUBLE_EQ(a.sigmaPx(), 1.0);
  EXPECT_LT(a.nisPerRowAt(a.sigma2()), 0.1);
}

TEST(PixelNoise, RightAtTheTruthItStaysAtTheConfigAndAClearExcessMovesIt) {
  // The NIS at the truth scatters around 1: no raise below kRaiseAboveNisPerRow. Tracks 20 % worse
  // than configured (NIS 1.44 per row) are raised for.
  for (unsigned seed = 10; seed < 15; ++seed) {
    std::mt19937 rng(seed);
    PixelNoiseAdapter a(options(), sq(0.5), kFocal), b(options(), sq(0.5), kFocal);
    for (int i = 0; i < 400; ++i) {
      feed(0.5, 0.5, &rng, &a);
      feed(0.6, 0.5, &rng, &b);
    }
    a.update();
    b.update();
    EXPECT_DOUBLE_EQ(a.sigmaPx(), 0.5) << "seed " << seed;
    EXPECT_NEAR(b.sigmaPx(), 0.6, 0.6 * 0.05) << "seed " << seed;
  }
}

TEST(PixelNoise, ATailOfBadTracksDoesNotRaiseItTheBulkDoes) {
  // 5 % of the features 20x off: uncapped, the mean NIS per row would be ~21; each counts at most
  // at its gate (chi2_0.95(35) = 49.8, 1.42 per row).
  std::mt19937 rng(3);
  std::bernoulli_distribution wrong(0.05);
  PixelNoiseAdapter a(options(), sq(0.5), kFocal);
  for (int i = 0; i < 400; ++i) feed(wrong(rng) ? 10.0 : 0.5, 0.5, &rng, &a);
  a.update();
  EXPECT_LT(a.sigmaPx(), 0.5 * 1.05);  // uncapped: sqrt(21) = 4.6x
  // The renders' kind of residuals: 85 % of the tracks good to 0.05 px, 15 % at 1 px, configured
  // 0.2 px. The tail alone is not raised for: the capped NIS is below 1 per row.
  std::bernoulli_distribution tail(0.15);
  PixelNoiseAdapter b(options(), sq(0.2), kFocal);
  for (int i = 0; i < 400; ++i) feed(tail(rng) ? 1.0 : 0.05, 0.2, &rng, &b);
  b.update();
  EXPECT_LT(b.nisPerRowAt(sq(0.2)), 1.0);
  EXPECT_DOUBLE_EQ(b.sigmaPx(), 0.2);
  // Nearly all tracks (90 %) at 1 px: that is the camera, and the noise goes up.
  std::bernoulli_distribution half(0.9);
  PixelNoiseAdapter c(options(), sq(0.2), kFocal);
  for (int i = 0; i < 400; ++i) feed(half(rng) ? 1.0 : 0.05, 0.2, &rng, &c);
  c.update();
  EXPECT_GT(c.sigmaPx(), 0.4);
  EXPECT_NEAR(c.nisPerRowAt(c.sigma2()), 1.0, 0.01);
}

TEST(PixelNoise, WaitsForEnoughFeaturesClampsAndResets) {
  std::mt19937 rng(5);
  PixelNoiseOptions o = options();
  o.max_px = 1.5;
  PixelNoiseAdapter a(o, sq(0.3), kFocal);
  for (int i = 0; i < o.min_features - 1; ++i) feed(5.0, 0.3, &rng, &a);
  a.update();
  EXPECT_DOUBLE_EQ(a.sigmaPx(), 0.3);
  feed(5.0, 0.3, &rng, &a);
  a.update();
  EXPECT_NEAR(a.sigmaPx(), 1.5, 1e-9);  // truth 5 px, clamped at max_px
  // Measured over the first window_features, then held: later features, better or worse, change nothing.
  for (int i = 0; i < o.window_features; ++i) feed(5.0, 1.5, &rng, &a);
  a.update();
  EXPECT_TRUE(a.held());
  EXPECT_EQ(a.samples(), static_cast<std::size_t>(o.window_features));
  for (int i = 0; i < 100; ++i) feed(0.1, 1.5, &rng, &a);
  a.update();
  EXPECT_NEAR(a.sigmaPx(), 1.5, 1e-9);
  a.reset();  // a new start measures again
  EXPECT_DOUBLE_EQ(a.sigmaPx(), 0.3);
  EXPECT_EQ(a.samples(), 0u);
  EXPECT_FALSE(a.held());
  o.adaptive = false;
  PixelNoiseAdapter fixed(o, sq(0.3), kFocal);
  for (int i = 0; i < 400; ++i) feed(5.0, 0.3, &rng, &fixed);
  fixed.update();
  EXPECT_DOUBLE_EQ(fixed.sigmaPx(), 0.3);
}

TEST(PixelNoise, RefusesNonFiniteSamplesAndBadOptions) {
  PixelNoiseAdapter a(options(), sq(1.0), kFocal);
  a.addFeature(std::nan(""), 10, sq(1.0), 18.3);
  a.addFeature(1.0, 10, std::numeric_limits<double>::infinity(), 18.3);
  a.addFeature(1.0, 0, sq(1.0), 18.3);
  a.addFeature(-1.0, 10, sq(1.0), 18.3);
  EXPECT_EQ(a.samples(), 0u);
  PixelNoiseOptions o;
  o.min_features = o.window_features + 1;
  EXPECT_NE(o.validate().find("min_features"), std::string::npos);
  EstimatorOptions eo;
  eo.pixel_noise.max_px = -1.0;
  EXPECT_NE(eo.validate().find("pixel_noise_max_px"), std::string::npos);
  EXPECT_TRUE(PixelNoiseOptions().validate().empty());
}

namespace {

struct NoiseRun {
  SimRunResult r;
  double noise_at_20s = 0.0;
};

NoiseRun runFeatureSim(double true_px, double configured_px, bool adaptive, unsigned seed) {
  FeatureSimOptions so;
  so.duration_s = 30.0;
  so.seed = seed;
  so.pixel_noise_px = true_px;
  const SimData d = simulate(so);
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  eo.pixel_noise_std_px = configured_px;
  eo.pixel_noise.adaptive = adaptive;
  NoiseRun n;
  n.r = runEstimatorOnSim(d, eo, seed + 100, /*perturb_initial=*/true);
  const std::size_t k20 = static_cast<std::size_t>(20.0 * so.cam_rate_hz) - 2;  // frame 0 initializes
  if (n.r.pixel_noise_px.size() > k20) n.noise_at_20s = n.r.pixel_noise_px[k20];
  return n;
}

}  // namespace

TEST(PixelNoiseOnSimulation, AFilterConfiguredWithTooSmallANoiseRaisesIt) {
  // Feature-level simulation (exact projections + white pixel noise of 1 px), the filter configured
  // at 0.3 px. Adaptive: after 20 s the noise in use is within 15 % of the truth, and the run is about
  // as accurate and as consistent as one configured right. Fixed at 0.3 px: over-confident.
  double rms_adaptive = 0.0, rms_right = 0.0, rms_fixed = 0.0, nees_pos = 0.0, nees_rot = 0.0;
  double nees_pos_fixed = 0.0;
  const unsigned seeds[] = {1, 2, 3};
  for (const unsigned seed : seeds) {
    const NoiseRun a = runFeatureSim(1.0, 0.3, true, seed);
    const NoiseRun right = runFeatureSim(1.0, 1.0, false, seed);
    const NoiseRun fixed = runFeatureSim(1.0, 0.3, false, seed);
    ASSERT_FALSE(a.r.diverged) << a.r.message;
    EXPECT_NEAR(a.noise_at_20s, 1.0, 0.15) << "seed " << seed;
    rms_adaptive += a.r.rms_pos_err_m / 3;
    rms_right += right.r.rms_pos_err_m / 3;
    rms_fixed += fixed.r.rms_pos_err_m / 3;
    nees_pos += a.r.mean_nees_pos / 3;
    nees_rot += a.r.mean_nees_rot / 3;
    nees_pos_fixed += fixed.r.mean_nees_pos / 3;
  }
  std::printf("truth 1 px, configured 0.3 px: RMS adaptive %.4f m, configured right (1 px) %.4f m, fixed at 0.3 px "
              "%.4f m; NEES adaptive orientation %.2f position %.2f, fixed position %.2f\n",
              rms_adaptive, rms_right, rms_fixed, nees_rot, nees_pos, nees_pos_fixed);
  EXPECT_LT(rms_adaptive, 1.15 * rms_right);
  EXPECT_LT(nees_pos, 4.2);
  EXPECT_LT(nees_rot, 4.2);
}

TEST(PixelNoiseOnSimulation, ANoiseConfiguredTooLargeIsKept) {
  // Truth 0.3 px, configured 1 px: the residuals would allow less, the filter does not go below the config.
  const NoiseRun a = runFeatureSim(0.3, 1.0, true, 1);
  ASSERT_FALSE(a.r.diverged) << a.r.message;
  ASSERT_FALSE(a.r.pixel_noise_px.empty());
  for (const double px : a.r.pixel_noise_px) ASSERT_DOUBLE_EQ(px, 1.0);
}
