// IMU pre-integration: prediction against the analytic motion and the propagator, bias Jacobians
// against re-integration, measurement covariance against Monte-Carlo, and bad input.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "mono_msckf/core/imu/preintegration.h"
#include "mono_msckf/core/imu/propagator.h"
#include "support/analytic_trajectory.h"

using namespace mono_msckf;
using mono_msckf::testing_support::AnalyticTrajectory;

namespace {

using Vec9 = Eigen::Matrix<double, 9, 1>;

constexpr double kImuRate = 200.0;
const Vec3 kGravity(0.0, 0.0, -9.81);  // the analytic trajectory's gravity
// Biases of the simulated IMU (gyro rad/s, accel m/s^2), typical EuRoC magnitudes.
const Vec3 kBg(0.012, -0.021, 0.0075);
const Vec3 kBa(0.09, -0.06, 0.11);

// Noiseless readings of the trajectory over [t0, t0 + duration] at `rate_hz`, plus constant biases.
std::vector<ImuSample> biasedImu(const AnalyticTrajectory& traj, double t0, double duration, double rate_hz,
                                 const Vec3& bg, const Vec3& ba) {
  const int steps = static_cast<int>(std::lround(duration * rate_hz));
  std::vector<ImuSample> imu;
  for (int k = 0; k <= steps; ++k) {
    ImuSample s = traj.imu(t0 + k / rate_hz);
    s.gyro_rad_s += bg;
    s.accel_m_s2 += ba;
    imu.push_back(s);
  }
  return imu;
}

ImuPreintegration preintegrate(const std::vector<ImuSample>& imu, const Vec3& bg_lin, const Vec3& ba_lin,
                               const ImuNoise& noise = ImuNoise()) {
  ImuPreintegration pre(noise, bg_lin, ba_lin);
  for (const ImuSample& s : imu) EXPECT_TRUE(pre.addSample(s));
  return pre;
}

ImuState stateWithBiases(const AnalyticTrajectory& traj, double t, const Vec3& bg, const Vec3& ba) {
  ImuState s = traj.state(t);
  s.bg_rad_s = bg;
  s.ba_m_s2 = ba;
  return s;
}

struct StateError {
  double rot_rad = 0.0, vel_m_s = 0.0, pos_m = 0.0;
  void keepWorst(const StateError& e) {
    rot_rad = std::max(rot_rad, e.rot_rad);
    vel_m_s = std::max(vel_m_s, e.vel_m_s);
    pos_m = std::max(pos_m, e.pos_m);
  }
};

StateError stateError(const ImuState& a, const ImuState& b) {
  StateError e;
  e.rot_rad = angleBetween(a.q_w_b, b.q_w_b);
  e.vel_m_s = (a.v_b_in_w - b.v_b_in_w).norm();
  e.pos_m = (a.p_b_in_w - b.p_b_in_w).norm();
  return e;
}

ImuState propagateWithPropagator(ImuState s, const std::vector<ImuSample>& imu) {
  PropagatorOptions options;
  options.gravity_in_w = kGravity;
  const ImuPropagator prop(options);
  for (size_t k = 0; k + 1 < imu.size(); ++k) EXPECT_TRUE(propagated(prop.propagate(imu[k], imu[k + 1], &s, nullptr, nullptr)));
  return s;
}

// Error of `pre` relative to `ref` in the measurement's error state (right rotation perturbation).
Vec9 measurementError(const ImuPreintegration& pre, const ImuPreintegration& ref) {
  Vec9 e;
  e << logSO3(ref.dR().transpose() * pre.dR()), pre.dv() - ref.dv(), pre.dp() - ref.dp();
  return e;
}

struct PredictionWorst {
  StateError vs_truth, vs_propagator;
};

// Worst errors over several start times of windows of `duration` at `rate_hz`.
PredictionWorst predictionErrors(double duration, double rate_hz) {
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  PredictionWorst worst;
  for (double t_i : {0.0, 1.37, 4.21, 7.9, 12.05}) {
    const std::vector<ImuSample> imu = biasedImu(traj, t_i, duration, rate_hz, kBg, kBa);
    const ImuPreintegration pre = preintegrate(imu, kBg, kBa);
    EXPECT_NEAR(pre.dt(), duration, 1e-12);
    const ImuState s_i = stateWithBiases(traj, t_i, kBg, kBa);
    ImuState s_j;
    pre.predict(s_i, kGravity, &s_j);
    EXPECT_NEAR(s_j.t_s, t_i + duration, 1e-12);
    worst.vs_truth.keepWorst(stateError(s_j, stateWithBiases(traj, t_i + duration, kBg, kBa)));
    worst.vs_propagator.keepWorst(stateError(s_j, propagateWithPropagator(s_i, imu)));
  }
  return worst;
}

}  // namespace

TEST(ImuPreintegration, PredictionReproducesAnalyticTrajectory) {
  // Readings carry biases and the linearization is at those biases: what remains is the midpoint
  // rule sampling a motion that is not linear between samples.
  const PredictionWorst w_short = predictionErrors(0.1, kImuRate);
  const PredictionWorst w_long = predictionErrors(1.0, kImuRate);
  const PredictionWorst w_long_400 = predictionErrors(1.0, 2.0 * kImuRate);
  for (const auto& row : {std::make_pair("0.1 s @200 Hz", w_short), std::make_pair("1 s @200 Hz", w_long),
                          std::make_pair("1 s @400 Hz", w_long_400)}) {
    std::printf("[figure] predict %-14s vs truth: rot %.2e rad, vel %.2e m/s, pos %.2e m | vs propagator: rot %.2e rad, "
                "vel %.2e m/s, pos %.2e m\n",
                row.first, row.second.vs_truth.rot_rad, row.second.vs_truth.vel_m_s, row.second.vs_truth.pos_m,
                row.second.vs_propagator.rot_rad, row.second.vs_propagator.vel_m_s, row.second.vs_propagator.pos_m);
  }
  // Bounds about 3x the measured worst cases. Measured, 0.1 s / 1 s at 200 Hz: vs truth rot 1.8e-6 /
  // 1.1e-5 rad, vel 1.6e-6 / 3.8e-5 m/s, pos 9.5e-7 / 2.1e-5 m; vs the propagator (its own model
  // differs by the same order) rot 9.0e-7 / 5.4e-6 rad, vel 7.0e-6 / 4.8e-5 m/s, pos 1.0e-6 / 2.5e-5 m.
  EXPECT_LT(w_short.vs_truth.rot_rad, 5e-6);
  EXPECT_LT(w_short.vs_truth.vel_m_s, 5e-6);
  EXPECT_LT(w_short.vs_truth.pos_m, 3e-6);
  EXPECT_LT(w_long.vs_truth.rot_rad, 4e-5);
  EXPECT_LT(w_long.vs_truth.vel_m_s, 1.2e-4);
  EXPECT_LT(w_long.vs_truth.pos_m, 6e-5);
  EXPECT_LT(w_short.vs_propagator.rot_rad, 3e-6);
  EXPECT_LT(w_short.vs_propagator.vel_m_s, 2e-5);
  EXPECT_LT(w_short.vs_propagator.pos_m, 3e-6);
  EXPECT_LT(w_long.vs_propagator.rot_rad, 2e-5);
  EXPECT_LT(w_long.vs_propagator.vel_m_s, 1.5e-4);
  EXPECT_LT(w_long.vs_propagator.pos_m, 8e-5);
  // Second-order integrator: doubling the rate divides the error by ~4.
  EXPECT_GT(w_long.vs_truth.pos_m / w_long_400.vs_truth.pos_m, 3.5);
  EXPECT_GT(w_long.vs_truth.rot_rad / w_long_400.vs_truth.rot_rad, 3.5);
}

TEST(ImuPreintegration, PredictionIsIndependentOfTheStartState) {
  // The measurement does not depend on the state at t_i: from an arbitrary start (attitude,
  // velocity, position) it predicts what the propagator integrates from there.
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const std::vector<ImuSample> imu = biasedImu(traj, 3.0, 1.0, kImuRate, kBg, kBa);
  const ImuPreintegration pre = preintegrate(imu, kBg, kBa);
  ImuState s_i;
  s_i.t_s = 3.0;
  s_i.q_w_b = Quaternion::exp(Vec3(0.4, -1.1, 2.5));
  s_i.v_b_in_w = Vec3(-1.5, 0.3, 2.0);
  s_i.p_b_in_w = Vec3(10.0, -4.0, 3.0);
  s_i.bg_rad_s = kBg;
  s_i.ba_m_s2 = kBa;
  ImuState s_j;
  pre.predict(s_i, kGravity, &s_j);
  const StateError e = stateError(s_j, propagateWithPropagator(s_i, imu));
  std::printf("[figure] arbitrary start state, 1 s: predict vs propagator rot %.2e rad, vel %.2e m/s, pos %.2e m\n",
              e.rot_rad, e.vel_m_s, e.pos_m);
  // Measured 4.8e-6 rad, 3.0e-5 m/s, 1.2e-5 m.
  EXPECT_LT(e.rot_rad, 1.5e-5);
  EXPECT_LT(e.vel_m_s, 1e-4);
  EXPECT_LT(e.pos_m, 4e-5);
  EXPECT_EQ(s_j.bg_rad_s, kBg);
  EXPECT_EQ(s_j.ba_m_s2, kBa);
}

namespace {

// Central-difference Jacobian of [dtheta, dv, dp] w.r.t. [bg_lin, ba_lin] by re-integration.
Eigen::Matrix<double, 9, 6> numericalBiasJacobian(const ImuPreintegration& pre, double h) {
  Eigen::Matrix<double, 9, 6> J;
  for (int c = 0; c < 6; ++c) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[c] = h;
    ImuPreintegration plus = pre, minus = pre;
    plus.repropagate(pre.bgLin() + d.head<3>(), pre.baLin() + d.tail<3>());
    minus.repropagate(pre.bgLin() - d.head<3>(), pre.baLin() - d.tail<3>());
    J.col(c) = (measurementError(plus, pre) - measurementError(minus, pre)) / (2.0 * h);
  }
  return J;
}

double relativeBlockError(const Mat3& analytic, const Eigen::Matrix<double, 9, 6>& numerical, int row, int col) {
  const Mat3 num = numerical.block<3, 3>(row, col);
  return (analytic - num).norm() / num.norm();
}

// Error of the first-order bias correction against re-integration at (bg, ba).
double correctionError(const ImuPreintegration& pre, const Vec3& bg, const Vec3& ba, bool apply_correction) {
  ImuPreintegration exact = pre;
  exact.repropagate(bg, ba);
  const Mat3 dR = apply_correction ? pre.correctedDR(bg) : pre.dR();
  const Vec3 dv = apply_correction ? pre.correctedDv(bg, ba) : pre.dv();
  const Vec3 dp = apply_correction ? pre.correctedDp(bg, ba) : pre.dp();
  Vec9 e;
  e << logSO3(exact.dR().transpose() * dR), dv - exact.dv(), dp - exact.dp();
  return e.norm();
}

}  // namespace

TEST(ImuPreintegration, BiasJacobiansMatchReintegration) {
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const std::vector<ImuSample> imu = biasedImu(traj, 2.0, 1.0, kImuRate, kBg, kBa);
  const ImuPreintegration pre = preintegrate(imu, kBg, kBa);
  const Eigen::Matrix<double, 9, 6> J = numericalBiasJacobian(pre, 1e-4);

  const double e_R_bg = relativeBlockError(pre.dR_dbg(), J, 0, 0);
  const double e_v_bg = relativeBlockError(pre.dv_dbg(), J, 3, 0);
  const double e_v_ba = relativeBlockError(pre.dv_dba(), J, 3, 3);
  const double e_p_bg = relativeBlockError(pre.dp_dbg(), J, 6, 0);
  const double e_p_ba = relativeBlockError(pre.dp_dba(), J, 6, 3);
  const double R_ba = J.block<3, 3>(0, 3).norm();  // the rotation does not depend on ba
  std::printf("[figure] bias Jacobians vs central differences (1 s, relative): dR/dbg %.1e, dv/dbg %.1e, dv/dba %.1e, "
              "dp/dbg %.1e, dp/dba %.1e; |d dR/dba| %.1e\n",
              e_R_bg, e_v_bg, e_v_ba, e_p_bg, e_p_ba, R_ba);
  for (double e : {e_R_bg, e_v_bg, e_v_ba, e_p_bg, e_p_ba}) EXPECT_LT(e, 1e-6);
  EXPECT_LT(R_ba, 1e-9);

  // First-order correction: its error against re-integration is second order in the bias change
  // (halving the change quarters it), and far below leaving the measurement uncorrected.
  const Vec3 dir_g = Vec3(0.6, -0.3, 0.74).normalized();
  const Vec3 dir_a = Vec3(-0.2, 0.9, 0.4).normalized();
  for (double scale : {1e-3, 1e-2}) {  // gyro bias change in rad/s (accel: 10x in m/s^2)
    const Vec3 bg = kBg + scale * dir_g, ba = kBa + 10.0 * scale * dir_a;
    const Vec3 bg_half = kBg + 0.5 * scale * dir_g, ba_half = kBa + 5.0 * scale * dir_a;
    const double e_full = correctionError(pre, bg, ba, true);
    const double e_half = correctionError(pre, bg_half, ba_half, true);
    const double e_none = correctionError(pre, bg, ba, false);
    std::printf("[figure] bias change %.0e rad/s, %.0e m/s^2: corrected error %.2e (half change %.2e, ratio %.2f), "
                "uncorrected %.2e\n",
                scale, 10.0 * scale, e_full, e_half, e_full / e_half, e_none);
    EXPECT_GT(e_full / e_half, 3.5);
    EXPECT_LT(e_full / e_half, 4.5);
    // Measured e_full / e_none = 5.1e-4 at 1e-3 rad/s, 5.1e-3 at 1e-2 rad/s.
    EXPECT_LT(e_full / e_none, 2.0 * scale);
  }
}

TEST(ImuPreintegration, RepropagateEqualsFreshIntegration) {
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const std::vector<ImuSample> imu = biasedImu(traj, 0.5, 0.3, kImuRate, kBg, kBa);
  ImuPreintegration pre = preintegrate(imu, Vec3::Zero(), Vec3::Zero());
  pre.repropagate(kBg, kBa);
  const ImuPreintegration fresh = preintegrate(imu, kBg, kBa);
  EXPECT_EQ(pre.bgLin(), kBg);
  EXPECT_EQ(pre.baLin(), kBa);
  EXPECT_DOUBLE_EQ(pre.dt(), fresh.dt());
  EXPECT_LT((pre.dR() - fresh.dR()).norm(), 1e-15);
  EXPECT_LT((pre.dv() - fresh.dv()).norm(), 1e-15);
  EXPECT_LT((pre.dp() - fresh.dp()).norm(), 1e-15);
  EXPECT_LT((pre.dp_dbg() - fresh.dp_dbg()).norm(), 1e-15);
  EXPECT_LT((pre.covariance() - fresh.covariance()).norm(), 1e-20);
  // Still accepts samples after re-integration.
  ImuSample next = traj.imu(0.8 + 1.0 / kImuRate);
  EXPECT_TRUE(pre.addSample(next));
  EXPECT_NEAR(pre.dt(), 0.3 + 1.0 / kImuRate, 1e-12);
}

namespace {

struct MonteCarloFigures {
  double min_ratio = 1e9, max_ratio = 0.0;  // sample variance / predicted, over the 9 diagonal entries
  double mean_nees = 0.0;
  Vec9 ratios;
};

MonteCarloFigures compareWithCovariance(const std::vector<Vec9>& errors, const Mat9& P) {
  MonteCarloFigures f;
  Mat9 S = Mat9::Zero();
  const Eigen::LLT<Mat9> llt(P);
  for (const Vec9& e : errors) {
    S += e * e.transpose();  // zero-mean errors: the reference is the noiseless pre-integration
    f.mean_nees += e.dot(llt.solve(e));
  }
  S /= static_cast<double>(errors.size());
  f.mean_nees /= static_cast<double>(errors.size());
  f.ratios = S.diagonal().cwiseQuotient(P.diagonal());
  f.min_ratio = f.ratios.minCoeff();
  f.max_ratio = f.ratios.maxCoeff();
  return f;
}

}  // namespace

TEST(ImuPreintegration, CovarianceMatchesMonteCarlo) {
  // Noisy realisations of one motion: per-sample white noise of std density / sqrt(dt) on every
  // reading. The spread of [dtheta, dv, dp] around the noiseless pre-integration must be what
  // covariance() predicts, after 0.1 s and after 1 s.
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const ImuNoise noise;
  const double dt = 1.0 / kImuRate;
  const std::vector<ImuSample> clean = biasedImu(traj, 1.0, 1.0, kImuRate, kBg, kBa);
  const int short_steps = static_cast<int>(std::lround(0.1 * kImuRate));
  const ImuPreintegration ref_long = preintegrate(clean, kBg, kBa, noise);
  const ImuPreintegration ref_short =
      preintegrate(std::vector<ImuSample>(clean.begin(), clean.begin() + short_steps + 1), kBg, kBa, noise);

  const int runs = 2000;
  std::mt19937 rng(20240610);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double gyro_std = noise.gyro_noise_density / std::sqrt(dt);
  const double accel_std = noise.accel_noise_density / std::sqrt(dt);
  std::vector<Vec9> err_short, err_long;
  err_short.reserve(runs);
  err_long.reserve(runs);
  for (int r = 0; r < runs; ++r) {
    ImuPreintegration pre(noise, kBg, kBa);
    for (size_t k = 0; k < clean.size(); ++k) {
      ImuSample s = clean[k];
      s.gyro_rad_s += gyro_std * Vec3(normal(rng), normal(rng), normal(rng));
      s.accel_m_s2 += accel_std * Vec3(normal(rng), normal(rng), normal(rng));
      ASSERT_TRUE(pre.addSample(s));
      if (static_cast<int>(k) == short_steps) err_short.push_back(measurementError(pre, ref_short));
    }
    err_long.push_back(measurementError(pre, ref_long));
  }

  // runs * mean NEES ~ chi2(9 runs): mean 9, std sqrt(18 / runs) = 0.095; +-3.5 std (two-sided
  // probability 5e-4) gives the band. Each diagonal ratio has relative std sqrt(2 / runs) = 0.032,
  // so [0.85, 1.15] is +-4.7 std.
  // One known, one-sided model difference: covariance() treats the noise as continuous white noise
  // (density^2 per second), while midpoint sums of per-sample noise weigh the first and last
  // sample by 1/2, so the simulated spread is smaller by about 1/(2N) (rotation, velocity) to
  // 3/(4N) (position) over N intervals: 2.5-4% at 0.1 s, 0.4% at 1 s. The band's low side allows it.
  const double nees_band = 3.5 * std::sqrt(18.0 / runs);
  for (const auto& window : {std::make_pair(0.1, compareWithCovariance(err_short, ref_short.covariance())),
                             std::make_pair(1.0, compareWithCovariance(err_long, ref_long.covariance()))}) {
    const MonteCarloFigures& f = window.second;
    const double intervals = window.first * kImuRate;
    const double nees_low = 9.0 * (1.0 - 0.75 / intervals) - nees_band;
    const double nees_high = 9.0 + nees_band;
    std::printf("[figure] Monte-Carlo %d runs, %.1f s: mean NEES %.3f (band [%.2f, %.2f]); sample/predicted "
                "variance theta %.3f %.3f %.3f | v %.3f %.3f %.3f | p %.3f %.3f %.3f\n",
                runs, window.first, f.mean_nees, nees_low, nees_high, f.ratios[0], f.ratios[1], f.ratios[2],
                f.ratios[3], f.ratios[4], f.ratios[5], f.ratios[6], f.ratios[7], f.ratios[8]);
    EXPECT_GT(f.mean_nees, nees_low);
    EXPECT_LT(f.mean_nees, nees_high);
    EXPECT_GT(f.min_ratio, 0.85);
    EXPECT_LT(f.max_ratio, 1.15);
  }
  // The covariance grows with the window (random-walk-like), and the bias walk term is the
  // densities' dt-scaled diagonal.
  EXPECT_GT(ref_long.covariance().trace(), 10.0 * ref_short.covariance().trace());
  const Eigen::Matrix<double, 6, 6> W = ref_long.biasWalkCovariance();
  EXPECT_NEAR(W(0, 0), noise.gyro_random_walk * noise.gyro_random_walk * 1.0, 1e-18);
  EXPECT_NEAR(W(5, 5), noise.accel_random_walk * noise.accel_random_walk * 1.0, 1e-15);
  EXPECT_EQ(W(0, 1), 0.0);
}

namespace {

void expectSameMeasurement(const ImuPreintegration& a, const ImuPreintegration& b) {
  EXPECT_EQ(a.dt(), b.dt());
  EXPECT_EQ(a.dR(), b.dR());
  EXPECT_EQ(a.dv(), b.dv());
  EXPECT_EQ(a.dp(), b.dp());
  EXPECT_EQ(a.dR_dbg(), b.dR_dbg());
  EXPECT_EQ(a.covariance(), b.covariance());
}

}  // namespace

TEST(ImuPreintegration, RefusesBadSamples) {
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const std::vector<ImuSample> imu = biasedImu(traj, 0.0, 0.05, kImuRate, kBg, kBa);
  ImuPreintegration pre(ImuNoise(), kBg, kBa);
  ImuSample nan_first = imu[0];
  nan_first.gyro_rad_s.x() = std::nan("");
  EXPECT_FALSE(pre.addSample(nan_first));
  for (const ImuSample& s : imu) ASSERT_TRUE(pre.addSample(s));
  const ImuPreintegration before = pre;

  ImuSample s = imu.back();
  EXPECT_FALSE(pre.addSample(s)) << "duplicate timestamp";
  s.t_s -= 0.001;
  EXPECT_FALSE(pre.addSample(s)) << "backwards timestamp";
  s = traj.imu(imu.back().t_s + 0.005);
  ImuSample bad = s;
  bad.accel_m_s2.z() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(pre.addSample(bad));
  bad = s;
  bad.t_s = std::nan("");
  EXPECT_FALSE(pre.addSample(bad));
  bad = s;
  bad.gyro_rad_s.y() = std::nan("");
  EXPECT_FALSE(pre.addSample(bad));
  expectSameMeasurement(pre, before);
  // A refused sample does not poison the stream: a good one is still accepted.
  EXPECT_TRUE(pre.addSample(s));
  EXPECT_NEAR(pre.dt(), before.dt() + 0.005, 1e-12);
}

TEST(ImuPreintegration, FromBufferNeedsCoverage) {
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  ImuBuffer buffer;
  for (const ImuSample& s : biasedImu(traj, 0.0, 2.0, kImuRate, kBg, kBa)) ASSERT_EQ(buffer.push(s), ImuPushResult::kAccepted);

  // Image times between IMU samples: the ends are interpolated.
  const double t0 = 0.4037, t1 = 1.2111;
  ImuPreintegration pre(ImuNoise(), Vec3::Zero(), Vec3::Zero());
  ASSERT_TRUE(ImuPreintegration::fromBuffer(buffer, t0, t1, ImuNoise(), kBg, kBa, &pre));
  EXPECT_NEAR(pre.dt(), t1 - t0, 1e-12);
  EXPECT_EQ(pre.bgLin(), kBg);
  ImuState s_j;
  pre.predict(stateWithBiases(traj, t0, kBg, kBa), kGravity, &s_j);
  const StateError e = stateError(s_j, stateWithBiases(traj, t1, kBg, kBa));
  std::printf("[figure] fromBuffer [%.4f, %.4f] s (interpolated ends) vs truth: rot %.2e rad, vel %.2e m/s, "
              "pos %.2e m\n", t0, t1, e.rot_rad, e.vel_m_s, e.pos_m);
  // Measured 7.0e-6 rad, 2.7e-5 m/s, 1.0e-5 m (the interpolated ends add little to the midpoint error).
  EXPECT_LT(e.rot_rad, 2e-5);
  EXPECT_LT(e.vel_m_s, 1e-4);
  EXPECT_LT(e.pos_m, 3e-5);

  const ImuPreintegration kept = pre;
  EXPECT_FALSE(ImuPreintegration::fromBuffer(buffer, 1.5, 2.5, ImuNoise(), kBg, kBa, &pre)) << "past the end";
  EXPECT_FALSE(ImuPreintegration::fromBuffer(buffer, -0.1, 0.5, ImuNoise(), kBg, kBa, &pre)) << "before the start";
  EXPECT_FALSE(ImuPreintegration::fromBuffer(buffer, 1.0, 1.0, ImuNoise(), kBg, kBa, &pre)) << "empty interval";
  EXPECT_FALSE(ImuPreintegration::fromBuffer(buffer, 1.0, 0.5, ImuNoise(), kBg, kBa, &pre)) << "reversed interval";
  EXPECT_FALSE(ImuPreintegration::fromBuffer(ImuBuffer(), 0.0, 0.1, ImuNoise(), kBg, kBa, &pre)) << "empty buffer";
  expectSameMeasurement(pre, kept);
}
