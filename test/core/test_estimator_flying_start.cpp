// The Estimator started in flight (issue 10): no still part, init_mode auto. The static initializer
// never sees a still scene; the dynamic one must start the filter within 2 s of data, and the run
// after it must track about as well as one started from the truth at the same frame.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {

// ~1-2 m/s^2 of manoeuvring (the simulator's default, ~0.3 m/s^2, leaves the scale unobservable
// over 1.5 s and is refused; see test_dynamic_init).
FeatureSimOptions livelyFlight(std::uint32_t seed) {
  FeatureSimOptions so;
  so.duration_s = 24.0;
  so.seed = seed;
  so.trajectory.amplitude_m = Vec3(1.0, 0.8, 0.4);
  so.trajectory.omega_rad_s = Vec3(1.2, 1.5, 1.8);
  return so;
}

struct Track {
  double init_after_s = -1.0;   // data time from the first frame to the initialization
  double rms_err_m = 0.0;       // position error over the tracked span, aligned at the init frame
  double final_yaw_err_deg = 0.0;
  double nees5 = 0.0;           // mean NEES of roll, pitch and velocity (5 dof) over the span
  int poses = 0;
  bool diverged = false;
  std::string message;
};

// The rotation about z that turns the estimate's world onto the truth's at one pose (yaw is the
// gauge of a start from motion).
Mat3 yawAlignment(const ImuState& est, const ImuState& truth) {
  auto yawOf = [](const Quaternion& q) {
    const Mat3 R = q.toRotationMatrix();
    return std::atan2(R(1, 0), R(0, 0));
  };
  const double dyaw = yawOf(truth.q_w_b) - yawOf(est.q_w_b);
  return Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix();
}

// Position and yaw of the estimate aligned to the truth at the first pose (the gauge), then the
// RMS position error over the poses of [t_init, t_init + span_s].
double rmsAligned(const std::vector<ImuState>& est, const std::vector<ImuState>& truth) {
  if (est.empty()) return 1e9;
  const Mat3 Rz = yawAlignment(est.front(), truth.front());
  double s = 0.0;
  for (std::size_t k = 0; k < est.size(); ++k) {
    const Vec3 p = Rz * (est[k].p_b_in_w - est.front().p_b_in_w) + truth.front().p_b_in_w;
    s += (p - truth[k].p_b_in_w).squaredNorm();
  }
  return std::sqrt(s / est.size());
}

// Mean NEES of roll, pitch and velocity (yaw and position are the gauge: the estimate's world is
// turned onto the truth's by the yaw difference at the first pose, covariance included).
double meanNees5(const std::vector<ImuState>& est, const std::vector<Mat15>& P, const std::vector<ImuState>& truth) {
  if (est.empty()) return 0.0;
  const Mat3 Rz = yawAlignment(est.front(), truth.front());
  Eigen::Matrix<double, 6, 6> T = Eigen::Matrix<double, 6, 6>::Zero();
  T.topLeftCorner<3, 3>() = Rz;
  T.bottomRightCorner<3, 3>() = Rz;
  const int idx[5] = {0, 1, 3, 4, 5};
  double sum = 0.0;
  for (std::size_t k = 0; k < est.size(); ++k) {
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = logSO3(truth[k].q_w_b.toRotationMatrix() * (Rz * est[k].q_w_b.toRotationMatrix()).transpose());
    e.tail<3>() = truth[k].v_b_in_w - Rz * est[k].v_b_in_w;
    const Eigen::Matrix<double, 6, 6> Pr = T * P[k].topLeftCorner<6, 6>() * T.transpose();
    Eigen::Matrix<double, 5, 5> S;
    Eigen::Matrix<double, 5, 1> r;
    for (int a = 0; a < 5; ++a) {
      r(a) = e(idx[a]);
      for (int b = 0; b < 5; ++b) S(a, b) = Pr(idx[a], idx[b]);
    }
    sum += r.dot(S.ldlt().solve(r));
  }
  return sum / static_cast<double>(est.size());
}

// Feeds the sequence from t_start (IMU from 50 ms before, and one sample past each frame so that
// the frame is processed at once) for span_s of data after initialization.
Track run(const SimData& d, const EstimatorOptions& eo, double t_start, double span_s) {
  Estimator est(eo);
  Track tr;
  std::string w;
  std::size_t i = 0;
  while (i < d.imu.size() && d.imu[i].t_s < t_start - 0.05) ++i;
  std::vector<ImuState> e, g;
  std::vector<Mat15> P;
  double t_init = -1.0, first_frame = -1.0;
  for (std::size_t f = 0; f < d.frames.size(); ++f) {
    const FeatureFrame& fr = d.frames[f];
    if (fr.t_s < t_start) continue;
    if (first_frame < 0) first_frame = fr.t_s;
    if (t_init >= 0 && fr.t_s > t_init + span_s) break;
    while (i < d.imu.size() && d.imu[i].t_s <= fr.t_s + 0.006) est.addImu(d.imu[i++], &w);
    EstimatorOutput out;
    if (!est.addFeatures(fr, &out, &w)) tr.message = "frame refused: " + w;
    else if (!out.initialized) tr.message = out.health_message;
    if (out.just_initialized) {
      t_init = fr.t_s;
      tr.init_after_s = fr.t_s - first_frame;
      tr.message = out.health_message;
    }
    if (out.health == Health::kDiverged) {
      tr.diverged = true;
      tr.message = out.health_message;
      break;
    }
    if (out.initialized && out.frame_processed) {
      e.push_back(out.state);
      g.push_back(d.frame_truth[f]);
      P.push_back(out.P_imu);
    }
  }
  tr.poses = static_cast<int>(e.size());
  tr.rms_err_m = rmsAligned(e, g);
  tr.nees5 = meanNees5(e, P, g);
  return tr;
}

// The same span started from the truth at the same frame (the filter's default sim covariance).
double truthStartedRms(const SimData& d, const EstimatorOptions& eo, double t_init, double span_s) {
  Estimator est(eo);
  std::string w;
  std::size_t i = 0, f0 = 0;
  while (f0 < d.frames.size() && d.frames[f0].t_s < t_init - 1e-9) ++f0;
  while (i < d.imu.size() && d.imu[i].t_s <= d.frames[f0].t_s + 1e-9) est.addImu(d.imu[i++], &w);
  Mat15 P = Mat15::Zero();
  P.diagonal() << Vec3::Constant(1e-5), Vec3::Constant(4e-4), Vec3::Constant(1e-8), Vec3::Constant(2.5e-5),
      Vec3::Constant(2.5e-3);
  P(2, 2) = 1e-8;  // yaw: the gauge
  EXPECT_TRUE(est.initialize(d.frame_truth[f0], P, &w)) << w;
  std::vector<ImuState> e{d.frame_truth[f0]}, g{d.frame_truth[f0]};
  for (std::size_t f = f0 + 1; f < d.frames.size() && d.frames[f].t_s <= t_init + span_s; ++f) {
    while (i < d.imu.size() && d.imu[i].t_s <= d.frames[f].t_s + 0.006) est.addImu(d.imu[i++], &w);
    EstimatorOutput out;
    est.addFeatures(d.frames[f], &out, &w);
    if (out.initialized && out.frame_processed) {
      e.push_back(out.state);
      g.push_back(d.frame_truth[f]);
    }
  }
  return rmsAligned(e, g);
}

}  // namespace

TEST(EstimatorFlyingStart, InitializesFromMotionAndTracks) {
  const double span_s = 8.0;
  int tried = 0, started = 0;
  double worst_delay = 0.0, ratio_sum = 0.0, rms_sum = 0.0, truth_sum = 0.0, nees_sum = 0.0;
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const FeatureSimOptions so = livelyFlight(seed);
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.init_mode = InitMode::kAuto;
    for (double t_start : {2.0, 7.0, 12.0}) {
      ++tried;
      const Track tr = run(d, eo, t_start, span_s);
      if (tr.init_after_s < 0 || tr.diverged) {
        ADD_FAILURE() << "seed " << seed << " start " << t_start << ": " << (tr.diverged ? "diverged: " : "never started: ")
                      << tr.message;
        continue;
      }
      ++started;
      const double t_init = t_start + tr.init_after_s;
      const double rms_truth = truthStartedRms(d, eo, t_init, span_s);
      const double ratio = tr.rms_err_m / std::max(rms_truth, 1e-3);
      std::printf("[flying start] seed %u from %.1f s: initialized after %.2f s of data; %d poses, RMS %.3f m "
                  "(truth-started %.3f m, ratio %.2f), NEES roll/pitch/velocity %.2f (5 dof)\n  %s\n",
                  seed, t_start, tr.init_after_s, tr.poses, tr.rms_err_m, rms_truth, ratio, tr.nees5,
                  tr.message.c_str());
      nees_sum += tr.nees5;
      worst_delay = std::max(worst_delay, tr.init_after_s);
      ratio_sum += ratio;
      rms_sum += tr.rms_err_m;
      truth_sum += rms_truth;
      EXPECT_LE(tr.init_after_s, 2.0) << "seed " << seed << " start " << t_start;
      EXPECT_LT(tr.rms_err_m, 0.15) << "seed " << seed << " start " << t_start;
    }
  }
  std::printf("[flying start] %d/%d started, worst delay %.2f s, mean RMS %.3f m vs truth-started %.3f m "
              "(mean ratio %.2f), mean NEES roll/pitch/velocity %.2f (5 dof)\n",
              started, tried, worst_delay, rms_sum / std::max(started, 1), truth_sum / std::max(started, 1),
              ratio_sum / std::max(started, 1), nees_sum / std::max(started, 1));
  EXPECT_EQ(started, tried);
  // Issue 10 target: the run after a dynamic start within 1.5x of one started from the truth. It
  // does better than 1.0: the kept keyframes are clones with their tracks from the first frame
  // (1.08 when only the last frame's state was handed over), the truth start has no clones yet.
  EXPECT_LT(ratio_sum / std::max(started, 1), 1.0);
  // And consistent: roll, pitch and velocity errors within their covariance (5 dof), the kept
  // keyframes' observations counted once (init/window_optimizer.h).
  const double nees = nees_sum / std::max(started, 1);
  EXPECT_LT(nees, 2.0 * 5);
  EXPECT_GT(nees, 5.0 / 4.0);
}

TEST(EstimatorFlyingStart, ModerateMotionStartsOverALongerWindow) {
  // ~0.5 m/s^2 (between the default flight and livelyFlight): over 1.5 s the scale is
  // unobservable; the estimator then retries over a longer window (dynamic_init.max_window_s).
  // Against the same runs with the window held at 1.5 s.
  const double span_s = 6.0;
  int tried = 0, started_grow = 0, started_fixed = 0;
  double delay_grow = 0.0, delay_fixed = 0.0, rms_grow = 0.0;
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    FeatureSimOptions so = livelyFlight(seed);
    so.trajectory.amplitude_m = Vec3(0.5, 0.4, 0.2);
    so.trajectory.omega_rad_s = Vec3(1.0, 1.25, 1.5);
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.init_mode = InitMode::kDynamic;
    EstimatorOptions fixed = eo;
    fixed.dynamic_init.max_window_s = fixed.dynamic_init.window_duration_s;
    for (double t_start : {2.0, 7.0, 12.0}) {
      ++tried;
      const Track g = run(d, eo, t_start, span_s);
      const Track f = run(d, fixed, t_start, span_s);
      std::printf("[moderate] seed %u from %.1f s: growing window started after %.2f s (RMS %.3f m), "
                  "1.5 s window after %.2f s\n  %s\n", seed, t_start, g.init_after_s, g.rms_err_m,
                  f.init_after_s, g.message.c_str());
      // A run that never started counts with the whole data it waited through.
      const double wait_cap = d.frames.back().t_s - t_start;
      if (g.init_after_s >= 0 && !g.diverged) {
        ++started_grow;
        rms_grow += g.rms_err_m;
        EXPECT_LT(g.rms_err_m, 0.15) << "seed " << seed << " start " << t_start;
      }
      if (f.init_after_s >= 0 && !f.diverged) ++started_fixed;
      delay_grow += g.init_after_s >= 0 ? g.init_after_s : wait_cap;
      delay_fixed += f.init_after_s >= 0 ? f.init_after_s : wait_cap;
    }
  }
  std::printf("[moderate] growing window: %d/%d started, mean delay %.2f s, mean RMS %.3f m; "
              "1.5 s window: %d/%d started, mean delay %.2f s\n", started_grow, tried, delay_grow / tried,
              rms_grow / std::max(started_grow, 1), started_fixed, tried, delay_fixed / tried);
  EXPECT_EQ(started_grow, tried);
  EXPECT_LE(delay_grow / tried, 3.0);  // 2.5-3.0 s measured: the data must first span the window
  EXPECT_LT(started_fixed, tried);      // the case exists: 1/9 measured
  EXPECT_LT(delay_grow, 0.5 * delay_fixed);
}

TEST(EstimatorFlyingStart, StaticModeWaitsAndSaysSo) {
  const FeatureSimOptions so = livelyFlight(1);
  const SimData d = simulate(so);
  EstimatorOptions eo = defaultSimEstimatorOptions(so);
  eo.init_mode = InitMode::kStatic;
  const Track tr = run(d, eo, 2.0, 4.0);
  EXPECT_LT(tr.init_after_s, 0.0) << "static mode started in flight: " << tr.message;
}

namespace {

struct Recovery {
  double restart_t = -1.0;       // data time of the reset (asked for, or after kDiverged)
  double reinit_after_s = -1.0;  // data time from the reset to the next initialization
  double rms_after_m = 1e9;      // RMS position error over span_s after the re-initialization
  bool diverged_seen = false;
  std::string message;
};

// Runs from t_start; `fault(t, sample)` may corrupt the IMU; at reset_at_t (if > 0) reset() is called
// as the reset service does; a kDiverged output is answered with reset() as the nodelet and the
// offline runner do. Then measures the re-initialization and the tracking after it.
Recovery runWithRecovery(const SimData& d, const EstimatorOptions& eo, double t_start, double reset_at_t,
                         const std::function<void(double, ImuSample*)>& fault, double span_s) {
  Estimator est(eo);
  Recovery rec;
  std::string w;
  std::size_t i = 0;
  while (i < d.imu.size() && d.imu[i].t_s < t_start - 0.05) ++i;
  std::vector<ImuState> e, g;
  bool initialized_once = false;
  double t_reinit = -1.0;
  for (std::size_t f = 0; f < d.frames.size(); ++f) {
    const FeatureFrame& fr = d.frames[f];
    if (fr.t_s < t_start) continue;
    if (t_reinit >= 0 && fr.t_s > t_reinit + span_s) break;
    while (i < d.imu.size() && d.imu[i].t_s <= fr.t_s + 0.006) {
      ImuSample s = d.imu[i++];
      if (fault) fault(s.t_s, &s);
      est.addImu(s, &w);
    }
    if (reset_at_t > 0 && rec.restart_t < 0 && initialized_once && fr.t_s >= reset_at_t) {
      est.reset();
      rec.restart_t = fr.t_s;
    }
    EstimatorOutput out;
    est.addFeatures(fr, &out, &w);
    if (out.health == Health::kDiverged) {
      if (rec.restart_t < 0) {
        rec.diverged_seen = true;
        rec.restart_t = fr.t_s;
        rec.message = out.health_message;
      }
      est.reset();
      continue;
    }
    if (out.just_initialized) {
      if (rec.restart_t >= 0 && t_reinit < 0) {
        t_reinit = fr.t_s;
        rec.reinit_after_s = fr.t_s - rec.restart_t;
        rec.message += (rec.message.empty() ? "" : "; ") + out.health_message;
      }
      initialized_once = true;
    }
    if (t_reinit >= 0 && out.initialized && out.frame_processed) {
      e.push_back(out.state);
      g.push_back(d.frame_truth[f]);
    }
  }
  if (!e.empty()) rec.rms_after_m = rmsAligned(e, g);
  return rec;
}

}  // namespace

// A reset while flying (the reset service, or an operator): the filter starts again from motion.
TEST(EstimatorFlyingStart, ResetInFlightReinitializesFromMotion) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const FeatureSimOptions so = livelyFlight(seed);
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    const Recovery r = runWithRecovery(d, eo, 2.0, 8.0, nullptr, 6.0);
    std::printf("[reset in flight] seed %u: reset at %.2f s, re-initialized %.2f s later; RMS over the next 6 s "
                "%.3f m\n  %s\n",
                seed, r.restart_t, r.reinit_after_s, r.rms_after_m, r.message.c_str());
    ASSERT_GE(r.restart_t, 0.0) << "never initialized before the reset";
    EXPECT_GE(r.reinit_after_s, 0.0) << "never re-initialized";
    EXPECT_LE(r.reinit_after_s, 2.5);  // the dynamic window (1.5 s) and the retry period
    EXPECT_LT(r.rms_after_m, 0.15);
  }
}

// A divergence in the air (the accelerometer reads 3x for 1 s): detected, reset, and once the fault
// is over the filter starts again from motion and tracks.
TEST(EstimatorFlyingStart, DivergenceInFlightRecoversFromMotion) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const FeatureSimOptions so = livelyFlight(seed);
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    const double fault_from = 8.0, fault_to = 9.0;
    auto fault = [&](double t, ImuSample* s) {
      if (t >= fault_from && t < fault_to) s->accel_m_s2 *= 3.0;
    };
    const Recovery r = runWithRecovery(d, eo, 2.0, -1.0, fault, 6.0);
    std::printf("[divergence in flight] seed %u: kDiverged at %.2f s (fault %.1f-%.1f s), re-initialized %.2f s "
                "after the reset; RMS over the next 6 s %.3f m\n  %s\n",
                seed, r.restart_t, fault_from, fault_to, r.reinit_after_s, r.rms_after_m, r.message.c_str());
    EXPECT_TRUE(r.diverged_seen);
    EXPECT_GE(r.restart_t, fault_from);
    // kDiverged after health_diverged_after_s (1.5 s) of symptoms, which last to the fault's end at
    // least (measured: 1.50-1.55 s after it; nothing triangulates while the state is off).
    EXPECT_LE(r.restart_t, fault_to + 2.0);
    EXPECT_GE(r.reinit_after_s, 0.0) << "never re-initialized";
    // Tracking again at the latest 3.5 s after the fault is over (measured 2.55-2.60 s).
    EXPECT_LE(r.restart_t + r.reinit_after_s, fault_to + 3.5);
    EXPECT_LT(r.rms_after_m, 0.15);
  }
}
