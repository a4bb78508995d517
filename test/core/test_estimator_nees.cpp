// Monte-Carlo consistency of the filter on the feature-level simulation: >= 20 runs, each with
// its own landmarks, IMU noise, bias walk, pixel noise and initial error drawn from the initial
// covariance; and the unobservable directions (yaw, global position) with and without FEJ.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "support/feature_sim.h"
#include "support/sim_runner.h"
#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {
struct MonteCarloNees {
  double rot = 0.0, pos = 0.0, final_err_m = 0.0;
  int diverged = 0;
};

// runs x duration_s, each with its own landmarks, IMU noise, bias walk, pixel noise and initial
// error drawn from the initial covariance; NEES averaged over the frames of each run, then the runs.
MonteCarloNees monteCarlo(int runs, double duration_s, bool fej, unsigned seed0, const char* tag) {
  MonteCarloNees m;
  for (int k = 0; k < runs; ++k) {
    FeatureSimOptions so;
    so.duration_s = duration_s;
    so.features_per_frame = 80;
    so.seed = seed0 + k;
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.use_fej = fej;
    const SimRunResult r = runEstimatorOnSim(d, eo, 10 * seed0 + k, true);
    if (r.diverged) ++m.diverged;
    std::printf("[%s] run %2d: rot NEES %.2f  pos NEES %.2f  final pos err %.3f m  final rot err %.3f deg\n", tag, k,
                r.mean_nees_rot, r.mean_nees_pos, r.final_pos_err_m, r.final_rot_err_deg);
    m.rot += r.mean_nees_rot / runs;
    m.pos += r.mean_nees_pos / runs;
    m.final_err_m += r.final_pos_err_m / runs;
  }
  std::printf("[%s] %d runs x %.0f s, FEJ %s: average orientation NEES %.2f, position NEES %.2f (3 dof, ideal 3), "
              "mean final position error %.3f m\n", tag, runs, duration_s, fej ? "on" : "off", m.rot, m.pos, m.final_err_m);
  return m;
}
}  // namespace

// The default configuration: inside the two-sided 95 % band of the average NEES of 20 runs for
// 3 dof, [2.0, 4.2] (chi2(60)/20 quantiles).
TEST(EstimatorNees, MonteCarloTwentyRunsOfSixtySecondsInsideTheBand) {
  const MonteCarloNees m = monteCarlo(20, 60.0, EstimatorOptions().use_fej, 100, "nees");
  EXPECT_EQ(m.diverged, 0);
  EXPECT_GE(m.rot, 2.0);
  EXPECT_LE(m.rot, 4.2);
  EXPECT_GE(m.pos, 2.0);
  EXPECT_LE(m.pos, 4.2);
}

// The other setting of use_fej, on 10 runs: the same band for 10 runs ([1.7, 4.5], chi2(30)/10).
TEST(EstimatorNees, MonteCarloOtherFejSetting) {
  const bool fej = !EstimatorOptions().use_fej;
  const MonteCarloNees m = monteCarlo(10, 60.0, fej, 100, fej ? "nees fej" : "nees no-fej");
  EXPECT_EQ(m.diverged, 0);
  EXPECT_GE(m.rot, 1.7);
  EXPECT_LE(m.rot, 4.5);
  EXPECT_GE(m.pos, 1.7);
  EXPECT_LE(m.pos, 4.5);
}

namespace {
struct GaugeStd {
  double yaw_rad = 0.0;
  Vec3 pos_m = Vec3::Zero();
  bool ok = false;
  std::string why;
};

// Runs the filter from the truth with a wide prior on the unobservable directions (yaw 0.1 rad,
// position 1 m) and returns the final std of yaw (rotation about world z) and of each position axis.
// visual = false: the same frames without features (propagation and clones only).
GaugeStd gaugeStdAfter(const SimData& d, EstimatorOptions eo, bool visual) {
  Estimator est(eo);
  std::size_t i = 0;
  std::string w;
  auto feed = [&](double t) {
    while (i < d.imu.size() && (i == 0 || d.imu[i - 1].t_s < t)) est.addImu(d.imu[i++], &w);
  };
  const double t0 = d.frames.front().t_s;
  feed(t0);
  ImuState x0 = truthAt(d, t0);
  x0.bg_rad_s.setZero();
  x0.ba_m_s2.setZero();
  // The prior must itself respect the unobservable directions: a yaw error turns the velocity and
  // position with it (N_yaw = [e_z; e_z x v; e_z x p; 0; 0]); an uncorrelated yaw prior with a tight
  // velocity prior would make yaw observable through the velocity.
  Mat15 P0 = Mat15::Zero();
  P0.diagonal() << 1e-5, 1e-5, 1e-5, Vec3::Constant(4e-4), Vec3::Constant(1e-4),
      Vec3::Constant(eo.static_init.bg_std_rad_s * eo.static_init.bg_std_rad_s), Vec3::Constant(eo.static_init.ba_std_m_s2 * eo.static_init.ba_std_m_s2);
  Vec15 n_yaw = Vec15::Zero();
  const Vec3 e_z = Vec3::UnitZ();
  n_yaw.segment<3>(kErrTheta) = e_z;
  n_yaw.segment<3>(kErrVel) = e_z.cross(x0.v_b_in_w);
  n_yaw.segment<3>(kErrPos) = e_z.cross(x0.p_b_in_w);
  P0 += 0.1 * 0.1 * n_yaw * n_yaw.transpose();
  P0.block<3, 3>(kErrPos, kErrPos) += Mat3::Identity();  // global position: 1 m
  GaugeStd g;
  if (!est.initialize(x0, P0, &w)) return g;
  EstimatorOutput out;
  for (std::size_t f = 1; f < d.frames.size(); ++f) {
    feed(d.frames[f].t_s + eo.max_time_offset_s);
    FeatureFrame frame = d.frames[f];
    if (!visual) frame.features.clear();
    if (!est.addFeatures(frame, &out, &w) || out.health == Health::kDiverged) {
      g.why = out.health_message + " / " + w;
      return g;
    }
  }
  g.yaw_rad = std::sqrt(out.P_imu(2, 2));
  g.pos_m = out.P_imu.block<3, 3>(6, 6).diagonal().cwiseSqrt();
  g.ok = true;
  return g;
}
}  // namespace

// Yaw and global position are unobservable: visual updates must not make the filter more certain of
// them than the prior (plus propagation) allows. An EKF linearized at its latest estimates gains
// spurious information along them; first-estimate Jacobians keep the observability of the true system.
TEST(EstimatorNees, UnobservableYawAndPositionKeepTheirUncertainty) {
  FeatureSimOptions so;
  so.duration_s = 60.0;
  so.seed = 31;
  const SimData d = simulate(so);
  struct Variant {
    bool fej;
    int slam;
  };
  for (const Variant v : {Variant{true, 0}, Variant{true, 40}, Variant{false, 0}}) {
    const bool fej = v.fej;
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.use_fej = fej;
    eo.max_slam_features = v.slam;
    eo.health_monitor.enabled = false;  // the propagation-only run has no features to judge
    const GaugeStd prop = gaugeStdAfter(d, eo, false);
    const GaugeStd vis = gaugeStdAfter(d, eo, true);
    ASSERT_TRUE(prop.ok && vis.ok) << "propagation only: " << prop.why << "; visual: " << vis.why;
    std::printf("[observability] FEJ %s, %d SLAM features, 60 s: yaw std %.4f rad with visual updates vs %.4f "
                "propagation only (ratio %.3f); position std %.3f %.3f %.3f m (prior 1 m)\n",
                fej ? "on " : "off", v.slam, vis.yaw_rad, prop.yaw_rad, vis.yaw_rad / prop.yaw_rad, vis.pos_m.x(),
                vis.pos_m.y(), vis.pos_m.z());
    if (!fej) continue;  // printed for comparison (measured: 0.031 rad, 31 % of the prior)
    // With SLAM features too (their Jacobians at the points' first estimates): measured 0.1003 rad.
    // Propagation alone also grows the yaw drift of the gyro bias, which the camera does observe
    // (0.1 -> 0.20 rad here); the gauge part, the prior's 0.1 rad, must remain.
    EXPECT_GE(vis.yaw_rad, 0.95 * 0.1);
    EXPECT_LE(vis.yaw_rad, prop.yaw_rad);
    // Propagation alone lets the position std grow without bound (velocity unobserved); the gauge
    // part of it, the prior's 1 m, must remain.
    EXPECT_GE(vis.pos_m.minCoeff(), 0.95 * 1.0);
  }
}
