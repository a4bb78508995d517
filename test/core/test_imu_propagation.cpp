// IMU core: propagation accuracy, transition matrix vs numerical Jacobian, process noise
// consistency (Monte-Carlo NEES), covariance propagation with clones, and bad input.
#include <cstdio>
#include <iostream>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/imu/propagator.h"
#include "support/analytic_trajectory.h"

using namespace mono_msckf;
using mono_msckf::testing_support::AnalyticTrajectory;

namespace {

constexpr double kImuRate = 200.0;

// Applies an error-state vector to a nominal state, with the world-frame rotation error.
ImuState inject(const ImuState& s, const Vec15& dx) { return applyImuError(s, dx); }

// Error state of `truth` relative to `est` (truth = est (+) dx).
Vec15 difference(const ImuState& truth, const ImuState& est) {
  Vec15 dx;
  dx.segment<3>(kErrTheta) = (truth.q_w_b * est.q_w_b.inverse()).log();
  dx.segment<3>(kErrVel) = truth.v_b_in_w - est.v_b_in_w;
  dx.segment<3>(kErrPos) = truth.p_b_in_w - est.p_b_in_w;
  dx.segment<3>(kErrBg) = truth.bg_rad_s - est.bg_rad_s;
  dx.segment<3>(kErrBa) = truth.ba_m_s2 - est.ba_m_s2;
  return dx;
}

ImuState propagateAll(const ImuPropagator& prop, ImuState s, const std::vector<ImuSample>& imu, Mat15* Phi_total) {
  if (Phi_total) Phi_total->setIdentity();
  for (size_t k = 0; k + 1 < imu.size(); ++k) {
    Mat15 Phi;
    EXPECT_TRUE(propagated(prop.propagate(imu[k], imu[k + 1], &s, &Phi, nullptr)));
    if (Phi_total) *Phi_total = Phi * *Phi_total;
  }
  return s;
}

Mat15 numericalTransition(const ImuPropagator& prop, const ImuState& s0, const std::vector<ImuSample>& imu) {
  const ImuState nominal = propagateAll(prop, s0, imu, nullptr);
  Mat15 J;
  const double h = 1e-6;
  for (int i = 0; i < kImuErrorDim; ++i) {
    Vec15 d = Vec15::Zero();
    d[i] = h;
    const Vec15 plus = difference(propagateAll(prop, inject(s0, d), imu, nullptr), nominal);
    const Vec15 minus = difference(propagateAll(prop, inject(s0, -d), imu, nullptr), nominal);
    J.col(i) = (plus - minus) / (2.0 * h);
  }
  return J;
}

struct RandomCase {
  ImuState state;
  std::vector<ImuSample> imu;
};

RandomCase randomCase(std::mt19937& rng, int steps) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto vec = [&](double s) -> Vec3 { return Vec3(u(rng), u(rng), u(rng)) * s; };
  RandomCase c;
  c.state.q_w_b = Quaternion::exp(vec(3.0));
  c.state.v_b_in_w = vec(2.0);
  c.state.p_b_in_w = vec(5.0);
  c.state.bg_rad_s = vec(0.02);
  c.state.ba_m_s2 = vec(0.1);
  const Vec3 gyro = vec(2.0), gyro_rate = vec(5.0);
  const Vec3 accel = c.state.q_w_b.inverse().rotate(Vec3(0, 0, 9.81)) + vec(3.0), accel_rate = vec(20.0);
  for (int k = 0; k <= steps; ++k) {
    ImuSample s;
    s.t_s = 10.0 + k / kImuRate;
    s.gyro_rad_s = gyro + gyro_rate * (k / kImuRate) + vec(0.05);
    s.accel_m_s2 = accel + accel_rate * (k / kImuRate) + vec(0.2);
    c.imu.push_back(s);
  }
  return c;
}

// Relative error of the non-identity part of a transition matrix.
double relativeError(const Mat15& Phi, const Mat15& reference) {
  return (Phi - reference).norm() / (reference - Mat15::Identity()).norm();
}

PropagatorOptions optionsWith(TransitionModel model) {
  PropagatorOptions o;
  o.model = model;
  return o;
}

struct DriftResult {
  double pos_err_m, vel_err_m_s, att_err_deg, max_rate_rad_s, path_m;
};

DriftResult integrateAnalytic(double rate_hz, double duration_s) {
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const ImuPropagator prop{PropagatorOptions()};
  ImuState s = traj.state(0.0);
  const int steps = static_cast<int>(duration_s * rate_hz);
  ImuSample prev = traj.imu(0.0);
  DriftResult r{0, 0, 0, 0, 0};
  Vec3 last_p = s.p_b_in_w;
  for (int k = 1; k <= steps; ++k) {
    const ImuSample cur = traj.imu(k / rate_hz);
    r.max_rate_rad_s = std::max(r.max_rate_rad_s, cur.gyro_rad_s.norm());
    EXPECT_EQ(prop.propagate(prev, cur, &s, nullptr, nullptr), StepStatus::kOk);
    prev = cur;
    const Vec3 p = traj.state(k / rate_hz).p_b_in_w;
    r.path_m += (p - last_p).norm();
    last_p = p;
  }
  const ImuState truth = traj.state(steps / rate_hz);
  r.pos_err_m = (s.p_b_in_w - truth.p_b_in_w).norm();
  r.vel_err_m_s = (s.v_b_in_w - truth.v_b_in_w).norm();
  r.att_err_deg = angleBetween(s.q_w_b, truth.q_w_b) * 180.0 / M_PI;
  return r;
}

}  // namespace

TEST(ImuPropagation, ReproducesAnalyticTrajectoryOver60s) {
  const DriftResult r200 = integrateAnalytic(200.0, 60.0);
  const DriftResult r400 = integrateAnalytic(400.0, 60.0);
  std::printf("[figure] 60 s noiseless propagation at 200 Hz (max |w| %.2f rad/s, path %.0f m): position error "
              "%.1f mm (%.4f%% of path), velocity error %.2f mm/s, attitude error %.1e deg\n",
              r200.max_rate_rad_s, r200.path_m, r200.pos_err_m * 1e3, 100.0 * r200.pos_err_m / r200.path_m,
              r200.vel_err_m_s * 1e3, r200.att_err_deg);
  std::printf("[figure] same at 400 Hz: position error %.1f mm, attitude error %.1e deg (ratio %.2f: "
              "second-order convergence of the sampled linear-rate model)\n",
              r400.pos_err_m * 1e3, r400.att_err_deg, r200.pos_err_m / r400.pos_err_m);
  EXPECT_GT(r200.max_rate_rad_s, 1.9);
  // The remaining error is the sampling of a motion that is not linear between samples (eq. 57):
  // it shrinks as dt^2, which checks that the integrator itself adds nothing.
  EXPECT_LT(r200.pos_err_m, 0.1);
  EXPECT_LT(r200.att_err_deg, 1e-3);
  EXPECT_GT(r200.pos_err_m / r400.pos_err_m, 3.5);
  EXPECT_LT(r400.pos_err_m, 0.025);
}

TEST(ImuPropagation, TransitionMatchesNumericalJacobian) {
  std::mt19937 rng(11);
  const ImuPropagator closed{optionsWith(TransitionModel::kClosedForm)};
  const ImuPropagator paper{optionsWith(TransitionModel::kPaperEq69)};
  const ImuPropagator first{optionsWith(TransitionModel::kFirstOrder)};
  for (int steps : {1, 10}) {
    double worst_closed = 0, worst_paper = 0, worst_first = 0;
    for (int trial = 0; trial < 30; ++trial) {
      const RandomCase c = randomCase(rng, steps);
      const Mat15 J = numericalTransition(closed, c.state, c.imu);  // nominal is the same for all models
      Mat15 Phi_closed, Phi_paper, Phi_first;
      propagateAll(closed, c.state, c.imu, &Phi_closed);
      propagateAll(paper, c.state, c.imu, &Phi_paper);
      propagateAll(first, c.state, c.imu, &Phi_first);
      EXPECT_TRUE(hasImuTransitionStructure(Phi_closed, 1e-12));
      EXPECT_TRUE(hasImuTransitionStructure(Phi_paper, 1e-12));
      EXPECT_TRUE(hasImuTransitionStructure(Phi_first, 1e-12));
      worst_closed = std::max(worst_closed, relativeError(Phi_closed, J));
      worst_paper = std::max(worst_paper, relativeError(Phi_paper, J));
      worst_first = std::max(worst_first, relativeError(Phi_first, J));
    }
    std::printf("[figure] Phi vs numerical Jacobian over %2d step(s), worst of 30 (relative, non-identity part): "
                "closed form %.2e | paper eq.69 as printed %.2e | first order I+F dt %.2e\n",
                steps, worst_closed, worst_paper, worst_first);
    // Bounds about 3x the measured worst cases (1 step / 10 steps): closed form 5.9e-6 / 1.7e-6, the
    // printed eq. 69 8.0e-6 / 7.6e-6, first order 2.6e-2 / 1.2e-2.
    EXPECT_LT(worst_closed, 2e-5);
    EXPECT_LT(worst_paper, 3e-5);
    EXPECT_LT(worst_first, 8e-2);
    EXPECT_LT(worst_closed * 10.0, worst_first) << "closed form should be far better than first order";
    EXPECT_LT(worst_paper * 100.0, worst_first) << "the printed eq. 69 is a second-order model, not I + F dt";
  }
}

TEST(ImuPropagation, ProcessNoiseIsConsistentMonteCarloNees) {
  // 200 noisy realisations of the same 5 s motion: the propagated covariance must explain the
  // sample spread of the error state (NEES of the 15-dim error ~ 15).
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  PropagatorOptions opt;
  const ImuNoise& n = opt.noise;
  const ImuPropagator prop{opt};
  const int runs = 200;
  const int steps = static_cast<int>(5.0 * kImuRate);
  const double dt = 1.0 / kImuRate;
  std::vector<ImuSample> truth_imu;
  for (int k = 0; k <= steps; ++k) truth_imu.push_back(traj.imu(k * dt));
  const Vec3 bg0(-0.0022, 0.0207, 0.0758), ba0(0.05, -0.03, 0.08);

  std::mt19937 rng(21);
  std::normal_distribution<double> gauss(0.0, 1.0);
  auto noiseVec = [&](double sigma) -> Vec3 { return Vec3(gauss(rng), gauss(rng), gauss(rng)) * sigma; };
  double nees_sum = 0.0, nees_theta = 0.0, nees_pos = 0.0;
  for (int r = 0; r < runs; ++r) {
    Vec3 bg = bg0, ba = ba0;
    std::vector<ImuSample> meas(truth_imu.size());
    for (size_t k = 0; k < truth_imu.size(); ++k) {
      meas[k] = truth_imu[k];
      meas[k].gyro_rad_s += bg + noiseVec(n.gyro_noise_density / std::sqrt(dt));
      meas[k].accel_m_s2 += ba + noiseVec(n.accel_noise_density / std::sqrt(dt));
      bg += noiseVec(n.gyro_random_walk * std::sqrt(dt));
      ba += noiseVec(n.accel_random_walk * std::sqrt(dt));
    }
    ImuState est = traj.state(0.0);
    est.bg_rad_s = bg0;
    est.ba_m_s2 = ba0;
    Eigen::MatrixXd P = Eigen::MatrixXd::Identity(kImuErrorDim, kImuErrorDim) * 1e-14;
    for (size_t k = 0; k + 1 < meas.size(); ++k) {
      Mat15 Phi, Q;
      ASSERT_TRUE(propagated(prop.propagate(meas[k], meas[k + 1], &est, &Phi, &Q)));
      propagateCovariance(Phi, Q, &P);
    }
    ImuState truth = traj.state(steps * dt);
    truth.bg_rad_s = bg;
    truth.ba_m_s2 = ba;
    const Vec15 e = difference(truth, est);
    const Mat15 P15 = P;
    nees_sum += e.dot(P15.ldlt().solve(e));

    nees_theta += e.segment<3>(0).dot(P15.block<3, 3>(0, 0).ldlt().solve(e.segment<3>(0)));
    nees_pos += e.segment<3>(6).dot(P15.block<3, 3>(6, 6).ldlt().solve(e.segment<3>(6)));
  }
  const double mean = nees_sum / runs;
  std::printf("[figure] Monte-Carlo (%d runs, 5 s): mean NEES 15-dim %.2f (expect 15), attitude %.2f, "
              "position %.2f (expect 3)\n", runs, mean, nees_theta / runs, nees_pos / runs);
  // The mean of 200 chi2(15) draws has std 0.39: [13, 17.5] is a ~5-sigma band with room for the
  // eq. 72 approximation of the noise integral.
  EXPECT_GT(mean, 13.0);
  EXPECT_LT(mean, 17.5);
}

TEST(ImuPropagation, CovariancePropagationWithClonesMatchesFullMatrix) {
  std::mt19937 rng(31);
  const ImuPropagator prop{PropagatorOptions()};
  for (int clones : {0, 1, 10, 20}) {
    const int n = kImuErrorDim + 6 + 6 * clones;
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n);
    Eigen::MatrixXd P = A * A.transpose();
    // A 10-step product, as a filter accumulating Phi between two images would pass.
    const RandomCase c = randomCase(rng, 10);
    Mat15 Phi;
    propagateAll(prop, c.state, c.imu, &Phi);
    ASSERT_TRUE(hasImuTransitionStructure(Phi, 1e-12));
    const Mat15 Q = prop.processNoise(Phi, 0.05);
    Eigen::MatrixXd Phi_big = Eigen::MatrixXd::Identity(n, n);
    Phi_big.topLeftCorner(15, 15) = Phi;
    Eigen::MatrixXd Q_big = Eigen::MatrixXd::Zero(n, n);
    Q_big.topLeftCorner(15, 15) = Q;
    const Eigen::MatrixXd expected = Phi_big * P * Phi_big.transpose() + Q_big;
    propagateCovariance(Phi, Q, &P);
    EXPECT_LT((P - expected).norm() / expected.norm(), 1e-14) << clones << " clones";
    EXPECT_LT((P - P.transpose()).norm(), 1e-12);
  }
}

TEST(ImuPropagation, RefusesBadInputWithoutTouchingTheState) {
  const ImuPropagator prop{PropagatorOptions()};
  const AnalyticTrajectory traj = AnalyticTrajectory::lively();
  const ImuState s0 = traj.state(1.0);
  ImuSample a = traj.imu(1.0), b = traj.imu(1.005);

  auto expectUntouched = [&](const ImuState& s) {
    EXPECT_EQ(s.t_s, s0.t_s);
    EXPECT_EQ(s.p_b_in_w, s0.p_b_in_w);
    EXPECT_EQ(s.v_b_in_w, s0.v_b_in_w);
  };
  ImuState s = s0;
  ImuSample nan_gyro = b;
  nan_gyro.gyro_rad_s.x() = std::nan("");
  EXPECT_EQ(prop.propagate(a, nan_gyro, &s, nullptr, nullptr), StepStatus::kNonFiniteSample);
  expectUntouched(s);
  ImuSample inf_acc = b;
  inf_acc.accel_m_s2.z() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(prop.propagate(a, inf_acc, &s, nullptr, nullptr), StepStatus::kNonFiniteSample);
  expectUntouched(s);
  EXPECT_EQ(prop.propagate(a, a, &s, nullptr, nullptr), StepStatus::kNonPositiveDt);
  expectUntouched(s);
  EXPECT_EQ(prop.propagate(b, a, &s, nullptr, nullptr), StepStatus::kNonPositiveDt);
  expectUntouched(s);
  ImuSample far = traj.imu(2.0);
  EXPECT_EQ(prop.propagate(a, far, &s, nullptr, nullptr), StepStatus::kGapTooLong);
  expectUntouched(s);
  ImuState corrupt = s0;
  corrupt.v_b_in_w.y() = std::nan("");
  EXPECT_EQ(prop.propagate(a, b, &corrupt, nullptr, nullptr), StepStatus::kNonFiniteState);

  // A few dropped samples are bridged, with a warning status, and stay accurate.
  ImuSample later = traj.imu(1.03);
  Mat15 Phi, Q;
  EXPECT_EQ(prop.propagate(a, later, &s, &Phi, &Q), StepStatus::kBridgedLongStep);
  EXPECT_NEAR(s.t_s, 1.03, 1e-12);
  EXPECT_LT((s.p_b_in_w - traj.state(1.03).p_b_in_w).norm(), 1e-4);
  EXPECT_TRUE(Phi.allFinite() && Q.allFinite());
  EXPECT_GT(std::string(toString(StepStatus::kGapTooLong)).size(), 10u);
}

TEST(ImuPropagation, OptionsValidationNamesTheParameter) {
  PropagatorOptions o;
  EXPECT_EQ(o.validate(), "");
  o.noise.accel_noise_density = -1.0;
  EXPECT_NE(o.validate().find("accelerometer_noise_density"), std::string::npos);
  o = PropagatorOptions();
  o.noise.gyro_random_walk = std::nan("");
  EXPECT_NE(o.validate().find("gyroscope_random_walk"), std::string::npos);
  o = PropagatorOptions();
  o.max_dt_s = 0.001;
  EXPECT_NE(o.validate().find("imu_max_dt_s"), std::string::npos);
  o = PropagatorOptions();
  o.gravity_in_w = Vec3(0, 0, 0);
  EXPECT_NE(o.validate().find("gravity"), std::string::npos);
}
