// Dynamic initialization (initialization from motion) on the feature-level simulator: the SfM
// stage alone, the visual-inertial alignment, the whole initializer on flying starts (several
// start times and seeds) and its refusals on degenerate motion.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/imu/imu_buffer.h"
#include "mono_msckf/core/init/dynamic_init.h"
#include "mono_msckf/core/init/sfm.h"
#include "support/feature_sim.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {

double deg(double r) { return r * 180.0 / M_PI; }

init::SfmOptions sfmOptions() {
  init::SfmOptions o;
  o.min_parallax_deg = 1.0;
  return o;
}

// Frames of [t0, t0 + len], every `step`-th one (keyframes at 10 Hz from a 20 Hz camera).
std::vector<int> windowIndices(const SimData& d, double t0, double len, int step) {
  std::vector<int> idx;
  for (int i = 0; i < static_cast<int>(d.frames.size()); ++i)
    if (d.frames[i].t_s >= t0 && d.frames[i].t_s <= t0 + len) idx.push_back(i);
  std::vector<int> out;
  for (int k = static_cast<int>(idx.size()) - 1; k >= 0; k -= step) out.push_back(idx[k]);
  std::reverse(out.begin(), out.end());
  return out;
}

init::CameraPose trueCamera(const SimData& d, int frame) {
  const ImuState& x = d.frame_truth[frame];
  return init::cameraFromBody(x.q_w_b.toRotationMatrix(), x.p_b_in_w, d.extrinsics.q_b_c.toRotationMatrix(),
                              d.extrinsics.p_c_in_b);
}

}  // namespace

TEST(DynamicInitSfm, RecoversRelativePosesUpToScale) {
  FeatureSimOptions so;
  so.duration_s = 12.0;
  so.seed = 3;
  const SimData d = simulate(so);
  for (double t0 : {2.0, 5.0, 8.0}) {
    const std::vector<int> idx = windowIndices(d, t0, 1.5, 2);
    std::vector<FeatureFrame> kfs;
    for (int i : idx) kfs.push_back(d.frames[i]);
    init::SfmResult s;
    std::string why;
    ASSERT_TRUE(init::solveSfm(kfs, sfmOptions(), &s, &why)) << why;
    const init::CameraPose ref = trueCamera(d, idx[s.reference]);
    // Scale from the reference-to-last baseline.
    const init::CameraPose last = trueCamera(d, idx.back());
    const double scale = (last.p_c_in_w - ref.p_c_in_w).norm() / s.cams.back().p_c_in_w.norm();
    double worst_rot = 0.0, worst_pos = 0.0;
    for (size_t k = 0; k < idx.size(); ++k) {
      const init::CameraPose c = trueCamera(d, idx[k]);
      const Mat3 R_v_c = ref.R_w_c.transpose() * c.R_w_c;
      const Vec3 p_in_v = ref.R_w_c.transpose() * (c.p_c_in_w - ref.p_c_in_w);
      worst_rot = std::max(worst_rot, deg(logSO3(R_v_c.transpose() * s.cams[k].R_w_c).norm()));
      worst_pos = std::max(worst_pos, (scale * s.cams[k].p_c_in_w - p_in_v).norm());
    }
    std::printf("sfm t0 %.1f: ref %d parallax %.1f deg, %zu landmarks, rms %.2f px, rot err %.3f deg, pos err %.3f m\n",
                t0, s.reference, s.parallax_deg, s.landmarks.size(), s.reproj_rms_px, worst_rot, worst_pos);
    EXPECT_LT(worst_rot, 0.5);
    EXPECT_LT(worst_pos, 0.05);
    // 1 px per axis: sqrt(2) px per observation, more because the anchor bearing is held exact.
    EXPECT_LT(s.reproj_rms_px, 2.0);
  }
}

TEST(DynamicInitReprojection, AnalyticJacobiansMatchNumeric) {
  init::CameraPose a, t;
  a.R_w_c = expSO3(Vec3(0.1, -0.2, 0.3));
  a.p_c_in_w = Vec3(0.2, 0.1, -0.3);
  t.R_w_c = expSO3(Vec3(-0.05, 0.25, 0.1)) * a.R_w_c;
  t.p_c_in_w = Vec3(0.6, -0.1, 0.0);
  const init::Vec2 uv_a(0.1, -0.05), uv_obs(0.0, 0.0);
  const double rho = 0.3;
  init::InvDepthReprojection r0;
  ASSERT_TRUE(init::reprojectInvDepth(a, uv_a, rho, t, uv_obs, &r0));
  const double h = 1e-6;
  for (int c = 0; c < 13; ++c) {
    auto eval = [&](double s) {
      init::CameraPose aa = a, tt = t;
      double rr = rho;
      Vec3 d = Vec3::Zero();
      if (c < 12) d(c % 3) = s * h;
      if (c < 3) aa.R_w_c = expSO3(d) * a.R_w_c;
      else if (c < 6) aa.p_c_in_w += d;
      else if (c < 9) tt.R_w_c = expSO3(d) * t.R_w_c;
      else if (c < 12) tt.p_c_in_w += d;
      else rr += s * h;
      init::InvDepthReprojection r;
      init::reprojectInvDepth(aa, uv_a, rr, tt, uv_obs, &r, false);
      return r.r;
    };
    const init::Vec2 num = (eval(1.0) - eval(-1.0)) / (2 * h);
    const init::Vec2 ana = c < 6 ? init::Vec2(r0.J_anchor.col(c)) : c < 12 ? init::Vec2(r0.J_target.col(c - 6)) : r0.J_rho;
    EXPECT_LT((num - ana).norm(), 1e-6 * (1.0 + ana.norm())) << "column " << c;
  }
  // Body -> camera chain.
  const Mat3 R_w_b = expSO3(Vec3(0.3, 0.1, -0.4)), R_b_c = expSO3(Vec3(1.2, 0.0, 0.3));
  const Vec3 p_b(1, 2, 3), p_cb(0.05, -0.03, 0.01);
  const init::CameraPose c0 = init::cameraFromBody(R_w_b, p_b, R_b_c, p_cb);
  const Eigen::Matrix<double, 6, 6> M = init::cameraWrtBody(R_w_b, p_cb);
  for (int c = 0; c < 6; ++c) {
    Vec3 d = Vec3::Zero();
    d(c % 3) = h;
    const init::CameraPose c1 = c < 3 ? init::cameraFromBody(expSO3(d) * R_w_b, p_b, R_b_c, p_cb)
                                      : init::cameraFromBody(R_w_b, p_b + d, R_b_c, p_cb);
    Eigen::Matrix<double, 6, 1> num;
    num << logSO3(c1.R_w_c * c0.R_w_c.transpose()) / h, (c1.p_c_in_w - c0.p_c_in_w) / h;
    EXPECT_LT((num - M.col(c)).norm(), 1e-5) << "body column " << c;
  }
}

namespace {

// A flying start with some manoeuvring (~1-2 m/s^2): the simulator's default trajectory
// accelerates by ~0.3 m/s^2, too little to observe the scale in 1.5 s (see the refusal test).
void livelyFlight(FeatureSimOptions* so) {
  so->trajectory.amplitude_m = Vec3(1.0, 0.8, 0.4);
  so->trajectory.omega_rad_s = Vec3(1.2, 1.5, 1.8);
}

struct Outcome {
  bool ok = false;
  std::string why;
  DynamicInitResult r;
  double scale_err = 0.0;      // relative, travelled distance over the window
  double grav_err_deg = 0.0;   // gravity direction in the last body frame
  double vel_err = 0.0;        // m/s, after aligning yaw
  double bg_err = 0.0;         // rad/s
  double ba_err = 0.0;         // m/s^2
  double nees = 0.0;           // roll, pitch, velocity, gyro bias, accelerometer bias (11 dof)
  double window_nees = 0.0;    // the kept keyframes' poses (keep_window), gauge at the last one
  int window_dof = 0;
};

// Runs the initializer on the frames of [t_end - window, t_end] and compares with the truth,
// after removing the yaw the initializer is free to choose.
// window_s: the span the keyframes are taken from (0: opt.window_duration_s).
Outcome runAt(const SimData& d, double t_end, const DynamicInitOptions& opt, double window_s = 0.0) {
  const double span = window_s > 0.0 ? window_s : opt.window_duration_s;
  ImuBuffer imu(200000);
  for (const ImuSample& s : d.imu)
    if (s.t_s <= t_end + 0.1) imu.push(s);
  std::vector<FeatureFrame> window;
  for (const FeatureFrame& f : d.frames)
    if (f.t_s <= t_end && f.t_s >= t_end - span - 0.1) window.push_back(f);
  Outcome o;
  DynamicInitializer init(opt, d.extrinsics);
  o.ok = init.tryInitialize(window, imu, &o.r, &o.why, window_s);
  if (!o.ok) return o;
  const ImuState truth = truthAt(d, o.r.state.t_s);
  const Mat3 R_est = o.r.state.q_w_b.toRotationMatrix(), R_true = truth.q_w_b.toRotationMatrix();
  const Mat3 dR = R_est * R_true.transpose();
  const double yaw = std::atan2(dR(1, 0), dR(0, 0));
  const Mat3 Rz = expSO3(Vec3(0.0, 0.0, yaw));
  const Vec3 dtheta = logSO3(R_est * (Rz * R_true).transpose());
  const Vec3 dv = o.r.state.v_b_in_w - Rz * truth.v_b_in_w;
  const Vec3 dbg = o.r.state.bg_rad_s - truth.bg_rad_s;
  const Vec3 dba = o.r.state.ba_m_s2 - truth.ba_m_s2;
  o.grav_err_deg = deg(std::acos(std::min(1.0, (R_est.transpose() * Vec3(0, 0, -1)).dot(R_true.transpose() * Vec3(0, 0, -1)))));
  o.vel_err = dv.norm();
  o.bg_err = dbg.norm();
  o.ba_err = dba.norm();
  const ImuState first_true = truthAt(d, o.r.window_states.front().t_s);
  const double dist_est = (o.r.window_states.back().p_b_in_w - o.r.window_states.front().p_b_in_w).norm();
  const double dist_true = (truth.p_b_in_w - first_true.p_b_in_w).norm();
  o.scale_err = std::abs(dist_est / dist_true - 1.0);
  const int idx[11] = {0, 1, 3, 4, 5, 9, 10, 11, 12, 13, 14};
  Eigen::Matrix<double, 11, 1> e;
  Eigen::Matrix<double, 11, 11> P;
  const Vec15 full = (Vec15() << dtheta, dv, Vec3::Zero(), dbg, dba).finished();
  for (int i = 0; i < 11; ++i) {
    e(i) = full(idx[i]);
    for (int j = 0; j < 11; ++j) P(i, j) = o.r.P(idx[i], idx[j]);
  }
  o.nees = e.dot(P.ldlt().solve(e));
  // Kept keyframes: their pose errors in the estimate's world (yaw and origin are the last
  // keyframe's: the gauge), against the joint covariance's clone block.
  const int n_old = static_cast<int>(o.r.window_states.size()) - 1;
  if (o.r.P_window.rows() == 15 + 6 * n_old && n_old > 0) {
    Eigen::VectorXd ew(6 * n_old);
    const ImuState& last = o.r.window_states.back();
    for (int k = 0; k < n_old; ++k) {
      const ImuState& xk = o.r.window_states[k];
      const ImuState tk = truthAt(d, xk.t_s);
      ew.segment<3>(6 * k) = logSO3(xk.q_w_b.toRotationMatrix() * (Rz * tk.q_w_b.toRotationMatrix()).transpose());
      ew.segment<3>(6 * k + 3) = xk.p_b_in_w - (last.p_b_in_w + Rz * (tk.p_b_in_w - truth.p_b_in_w));
    }
    const Eigen::MatrixXd Pw = o.r.P_window.bottomRightCorner(6 * n_old, 6 * n_old);
    o.window_nees = ew.dot(Pw.ldlt().solve(ew));
    o.window_dof = 6 * n_old;
  }
  return o;
}

}  // namespace

TEST(DynamicInit, FlyingStartsSeveralTimesAndSeeds) {
  DynamicInitOptions opt;
  // The accelerometer-bias prior is the IMU's turn-on bias spec: the simulator draws it from
  // N(0, 0.05^2) per axis. In 1.5 s it trades against tilt (0.1 m/s^2 ~ 0.6 deg).
  opt.ba_prior_std_m_s2 = 0.05;
  int tried = 0, succeeded = 0;
  double worst_scale = 0, worst_grav = 0, worst_vel = 0, worst_bg = 0, nees_sum = 0, wnees_sum = 0;
  int wdof_sum = 0;
  std::vector<double> bg_errs;
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    FeatureSimOptions so;
    so.duration_s = 22.0;
    so.seed = seed;
    livelyFlight(&so);
    const SimData d = simulate(so);
    for (double t_end : {3.0, 6.5, 10.0, 13.5, 17.0, 20.5}) {
      ++tried;
      const Outcome o = runAt(d, t_end, opt);
      if (!o.ok) {
        std::printf("seed %u t %.1f: refused: %s\n", seed, t_end, o.why.c_str());
        continue;
      }
      ++succeeded;
      std::printf("seed %u t %.1f: scale err %.2f%% grav %.3f deg vel %.3f m/s bg %.5f ba %.3f NEES %.1f "
                  "(parallax %.1f, %d lm, rms %.2f px, imu chi2 %.2f, scale std %.1f%%, it %d)\n",
                  seed, t_end, 100 * o.scale_err, o.grav_err_deg, o.vel_err, o.bg_err, o.ba_err, o.nees,
                  o.r.parallax_deg, o.r.landmarks, o.r.reproj_rms_px, o.r.imu_chi2_per_dof,
                  100 * o.r.scale_rel_std, o.r.optimizer_iterations);
      worst_scale = std::max(worst_scale, o.scale_err);
      worst_grav = std::max(worst_grav, o.grav_err_deg);
      worst_vel = std::max(worst_vel, o.vel_err);
      worst_bg = std::max(worst_bg, o.bg_err);
      nees_sum += o.nees;
      wnees_sum += o.window_nees;
      wdof_sum += o.window_dof;
      EXPECT_TRUE(o.r.P_window.allFinite());
      EXPECT_EQ(o.r.P_window.rows(), 15 + 6 * (static_cast<int>(o.r.window_states.size()) - 1));
      if (o.r.P_window.rows() > 0) {
        EXPECT_LT((o.r.P_window.topLeftCorner<15, 15>() - o.r.P).norm(), 1e-12 * o.r.P.norm());
      }
      EXPECT_LT(o.scale_err, 0.05);
      EXPECT_LT(o.grav_err_deg, 1.0);
      EXPECT_LT(o.vel_err, 0.1);
      EXPECT_LT(o.bg_err, 0.008);  // limited by the ~0.1-0.3 deg of SfM rotation error over 1.5 s
      bg_errs.push_back(o.bg_err);
      EXPECT_TRUE(o.r.P.allFinite());
    }
  }
  const double mean_nees = succeeded ? nees_sum / succeeded : 0.0;
  std::printf("success %d/%d, worst scale %.2f%% grav %.3f deg vel %.3f m/s bg %.5f rad/s, mean NEES %.2f (11 dof)\n",
              succeeded, tried, 100 * worst_scale, worst_grav, worst_vel, worst_bg, mean_nees);
  EXPECT_GE(succeeded, tried - 2);
  ASSERT_FALSE(bg_errs.empty());
  std::nth_element(bg_errs.begin(), bg_errs.begin() + bg_errs.size() / 2, bg_errs.end());
  std::printf("median gyro-bias error %.5f rad/s (true bias std 0.003 per axis)\n", bg_errs[bg_errs.size() / 2]);
  EXPECT_LT(bg_errs[bg_errs.size() / 2], 0.003);
  // Consistent (not overconfident) and not uselessly inflated: 11 dof.
  EXPECT_LT(mean_nees, 2.0 * 11);
  EXPECT_GT(mean_nees, 11.0 / 8.0);
  // The kept keyframes' poses alike (6 dof each; the covariance is inflated as the state's).
  const double wnees_per_dof = wnees_sum / std::max(1, wdof_sum);
  std::printf("kept keyframes: NEES %.2f per dof over %d dof\n", wnees_per_dof, wdof_sum);
  EXPECT_LT(wnees_per_dof, 2.0);
  EXPECT_GT(wnees_per_dof, 1.0 / 8.0);
}

namespace {

// Refusal expected, its reason containing `expect`.
void expectRefused(const FeatureSimOptions& so, double t_end, const std::string& expect) {
  const SimData d = simulate(so);
  const Outcome o = runAt(d, t_end, DynamicInitOptions());
  std::printf("refusal case (%s): %s\n", expect.c_str(), o.ok ? "ACCEPTED" : o.why.c_str());
  EXPECT_FALSE(o.ok);
  EXPECT_NE(o.why.find(expect), std::string::npos) << o.why;
  EXPECT_EQ(o.why.rfind("dynamic init: ", 0), 0u) << o.why;
}

}  // namespace

TEST(DynamicInit, RefusesPureRotation) {
  FeatureSimOptions so;
  so.duration_s = 8.0;
  so.trajectory.amplitude_m = Vec3::Zero();  // turns on the spot (the lever arm alone moves the camera)
  so.trajectory.euler_amplitude_rad = Vec3(0.3, 0.3, 1.0);
  so.trajectory.euler_omega_rad_s = Vec3(1.2, 1.4, 0.8);
  for (double t : {3.0, 6.0}) expectRefused(so, t, "parallax");
}

TEST(DynamicInit, RefusesStationary) {
  FeatureSimOptions so;
  so.duration_s = 5.0;
  so.trajectory.amplitude_m = Vec3::Zero();
  so.trajectory.euler_amplitude_rad = Vec3::Zero();
  expectRefused(so, 4.0, "parallax");
}

TEST(DynamicInit, RefusesConstantVelocity) {
  // x = 30 sin(0.03 t - 0.09): 0.9 m/s through the room, at most 0.03 m/s^2; attitude still turns.
  FeatureSimOptions so;
  so.duration_s = 5.0;
  so.trajectory.amplitude_m = Vec3(30.0, 0.0, 0.0);
  so.trajectory.omega_rad_s = Vec3(0.03, 0.0, 0.0);
  so.trajectory.phase_rad = Vec3(-0.09, 0.0, 0.0);
  so.trajectory.euler_amplitude_rad = Vec3(0.1, 0.1, 0.2);
  for (double t : {3.0, 4.5}) expectRefused(so, t, "scale unobservable");
}

TEST(DynamicInit, GentleMotionObservesTheScaleOverALongerWindow) {
  // Moderate manoeuvring: 1.5 s is often too short for the scale, which the estimator answers by
  // retrying over a longer window (up to max_window_s). (The default flight, ~0.3 m/s^2 slowly
  // varying, stays unobservable even over 2.5 s: scale std 20-320 %.)
  const DynamicInitOptions opt;
  int refused_short = 0, ok_long = 0, n = 0;
  double worst_scale = 0.0, worst_grav = 0.0;
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    FeatureSimOptions so;
    so.duration_s = 14.0;
    so.seed = seed;
    so.trajectory.amplitude_m = Vec3(1.0, 0.8, 0.4);  // ~1 m/s^2, between the default and livelyFlight
    so.trajectory.omega_rad_s = Vec3(1.0, 1.25, 1.5);
    const SimData d = simulate(so);
    DynamicInitializer init(opt, d.extrinsics);
    for (double t : {4.0, 8.0, 12.0}) {
      ++n;
      const Outcome s = runAt(d, t, opt);
      if (!s.ok && init.refusedForExcitation(s.r)) ++refused_short;
      const Outcome l = runAt(d, t, opt, opt.max_window_s);
      std::printf("gentle seed %u t %.1f: %.1f s %s | %.1f s %s scale err %.2f%% grav %.2f deg (scale std %.1f%%, %d keyframes)\n",
                  seed, t, opt.window_duration_s, s.ok ? "ok" : s.why.c_str(), opt.max_window_s,
                  l.ok ? "ok" : l.why.c_str(), 100 * l.scale_err, l.grav_err_deg, 100 * l.r.scale_rel_std, l.r.keyframes);
      if (!l.ok) continue;
      ++ok_long;
      EXPECT_NEAR(l.r.window_states.back().t_s - l.r.window_states.front().t_s, opt.max_window_s, 0.11);
      worst_scale = std::max(worst_scale, l.scale_err);
      worst_grav = std::max(worst_grav, l.grav_err_deg);
    }
  }
  std::printf("gentle motion: %d/%d refused for the scale over %.1f s, %d/%d initialized over %.1f s, worst scale %.2f%% grav %.2f deg\n",
              refused_short, n, opt.window_duration_s, ok_long, n, opt.max_window_s, 100 * worst_scale, worst_grav);
  EXPECT_GE(refused_short, 3);  // the case exists: the short window does not see the scale
  EXPECT_EQ(ok_long, n);
  EXPECT_LT(worst_scale, 0.05);
  EXPECT_LT(worst_grav, 1.5);
}

TEST(DynamicInit, RefusesTooFewTracks) {
  FeatureSimOptions so;
  so.duration_s = 5.0;
  so.features_per_frame = 15;
  livelyFlight(&so);
  expectRefused(so, 4.0, "tracks");
}

TEST(DynamicInit, RefusesShortWindowAndInvalidOptions) {
  FeatureSimOptions so;
  so.duration_s = 3.0;
  livelyFlight(&so);
  const SimData d = simulate(so);
  DynamicInitOptions opt;
  const Outcome o = runAt(d, 1.6, opt);  // 0.6 s of frames only
  EXPECT_FALSE(o.ok);
  EXPECT_NE(o.why.find("window"), std::string::npos) << o.why;
  opt.min_parallax_deg = -1.0;
  EXPECT_EQ(opt.validate(), "min_parallax_deg must be in [0, 45], got -1.0");
  const Outcome o2 = runAt(d, 2.9, opt);
  EXPECT_FALSE(o2.ok);
  EXPECT_NE(o2.why.find("invalid option min_parallax_deg"), std::string::npos) << o2.why;
  EXPECT_EQ(DynamicInitOptions().validate(), "");
}
