#include "mono_msckf/core/init/dynamic_init.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/Geometry>

#include "mono_msckf/core/imu/preintegration.h"

namespace mono_msckf {

namespace {

std::string fmt(const char* f, double a, double b) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), f, a, b);
  return buf;
}

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

const OptionList<DynamicInitOptions>& dynamicInitOptionList() {
  using O = DynamicInitOptions;
  using checks::atLeast;
  using checks::positive;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("window_s", &O::window_duration_s, positive<double>(), "s",
          "frames of the last this much are the initializer's window")
        .add("min_window_s", &O::min_window_s, positive<double>(), "s", "its keyframes must span at least this")
        .add("max_window_s", &O::max_window_s, positive<double>(), "s",
             "gentle motion (scale unobservable): later attempts look back up to this")
        .add("min_keyframe_dt_s", &O::min_keyframe_dt_s, atLeast(0.0), "s",
             "keyframe spacing (a 20 Hz camera gives 10 Hz keyframes)")
        .add("max_keyframes", &O::max_keyframes, atLeast(3), "count", "keyframes in the window at most")
        .add("min_parallax_deg", &O::min_parallax_deg, checks::within(0.0, 45.0), "deg",
             "rotation-compensated parallax of the SfM reference pair at least (the slow EuRoC V2_01 take-off: "
             "0.87 deg in 1.5 s)")
        .add("min_tracks", &O::min_tracks, atLeast(8), "count", "tracks shared by that pair at least")
        .add("min_landmarks", &O::min_landmarks, atLeast(8), "count", "points triangulated in the window at least")
        .add("ransac_threshold_px", &O::ransac_threshold_px, positive<double>(), "px",
             "essential-matrix RANSAC inlier threshold (~3 pixel sigmas)")
        .add("pixel_noise_px", &O::pixel_noise_px, positive<double>(), "px",
             "observation std of the window optimization (its own: its covariance seeds the filter, and the "
             "start-from-motion figures were measured with 1 px)")
        .add("max_reproj_rms_px", &O::max_reproj_rms_px, positive<double>(), "px",
             "rms reprojection error of the window after optimization at most")
        .add("gravity_norm_tolerance_m_s2", &O::gravity_norm_tolerance_m_s2, positive<double>(), "m/s^2",
             "the aligned gravity's magnitude may differ from gravity_m_s2 by this much")
        .add("max_scale_rel_std", &O::max_scale_rel_std, checks::interval(0.0, true, 1.0, true), "",
             "relative std of the metric scale at most (weak excitation: refused)")
        .add("max_rotation_residual_deg", &O::max_rotation_residual_deg, positive<double>(), "deg",
             "gyro-vs-vision rotation residual per keyframe pair at most")
        .add("max_imu_chi2_per_dof", &O::max_imu_chi2_per_dof, positive<double>(), "",
             "whitened pre-integration residuals after optimization, per dof, at most")
        .add("max_iterations", &O::max_iterations, atLeast(1), "count", "window optimization iterations")
        .add("bg_prior_std_rad_s", &O::bg_prior_std_rad_s, positive<double>(), "rad/s",
             "prior std of the gyro bias in the window optimization")
        .add("ba_prior_std_m_s2", &O::ba_prior_std_m_s2, positive<double>(), "m/s^2",
             "prior std of the accelerometer bias in the window optimization")
        .add("yaw_std_rad", &O::yaw_std_rad, positive<double>(), "rad",
             "initial yaw std (unobservable: a gauge, as for the still start)")
        .add("position_std_m", &O::position_std_m, positive<double>(), "m",
             "initial position std (the origin is put at the last frame)")
        .add("covariance_inflation", &O::covariance_inflation, atLeast(1.0), "",
             "variance multiplier on the window's marginal at the handover")
        .add("min_roll_pitch_std_rad", &O::min_roll_pitch_std_rad, atLeast(0.0), "rad",
             "floor added (as a variance) after inflation")
        .add("min_vel_std_m_s", &O::min_vel_std_m_s, atLeast(0.0), "m/s", "velocity std floor")
        .add("min_bg_std_rad_s", &O::min_bg_std_rad_s, atLeast(0.0), "rad/s", "gyro bias std floor")
        .add("min_ba_std_m_s2", &O::min_ba_std_m_s2, atLeast(0.0), "m/s^2", "accelerometer bias std floor")
        .add("keep_window", &O::keep_window, checks::any<bool>(), "",
             "the initializer's keyframes become the first clones, their tracks go on")
        .rule("min_window_s <= window_s", [](const O& o) {
          return o.min_window_s <= o.window_duration_s ? std::string() : "min_window_s must be <= its window_s";
        })
        .rule("max_window_s >= window_s", [](const O& o) {
          return o.max_window_s >= o.window_duration_s ? std::string() : "max_window_s must be >= its window_s";
        })
        .rule("min_keyframe_dt_s <= window_s / 3", [](const O& o) {
          return o.min_keyframe_dt_s * 3 <= o.window_duration_s ? std::string()
                                                                : "min_keyframe_dt_s must be <= its window_s / 3";
        })
        .rule("(max_keyframes - 1) x min_keyframe_dt_s >= max_window_s (the keyframe cap must not cut the longest window short)", [](const O& o) {
          // The keyframe cap must not cut the longest window short (a silent cap hid a longer setting).
          const double span_s = (o.max_keyframes - 1) * o.min_keyframe_dt_s;
          if (!(o.min_keyframe_dt_s > 0.0 && o.max_window_s > span_s + 1e-9)) return std::string();
          std::ostringstream os;
          os << "max_window_s (" << o.max_window_s << " s) is longer than max_keyframes (" << o.max_keyframes
             << ") keyframes min_keyframe_dt_s (" << o.min_keyframe_dt_s << " s) apart can span (" << span_s << " s)";
          return os.str();
        });
    return l;
  }();
  return list;
}

std::string DynamicInitOptions::validate() const {
  std::string e = dynamicInitOptionList().errorText(*this);
  auto add = [&e](const std::string& m) { e += (e.empty() ? "" : "\n") + m; };
  // The four the estimator fills from its own options.
  if (!positive(focal_px)) add("focal_px must be > 0");
  if (!positive(pixel_noise_px)) add("pixel_noise_px must be > 0");
  const std::string n = imu_noise.validate();
  if (!n.empty()) add("imu_noise." + n);
  if (!positive(gravity_norm_m_s2)) add("gravity_norm_m_s2 must be > 0");
  if (!(gravity_norm_tolerance_m_s2 < gravity_norm_m_s2)) add("gravity_norm_tolerance_m_s2 must be < gravity_norm_m_s2");
  return e;
}

DynamicInitializer::DynamicInitializer(const DynamicInitOptions& opt, const Extrinsics& extrinsics)
    : opt_(opt), ex_(extrinsics), options_error_(opt.validate()) {}

std::vector<FeatureFrame> DynamicInitializer::selectKeyframes(const std::vector<FeatureFrame>& window,
                                                             double window_s) const {
  // Walk back from the newest frame (the handover time): keep a frame when it is at least
  // min_keyframe_dt_s older than the last kept one, within the window.
  std::vector<FeatureFrame> kfs;
  if (window.empty()) return kfs;
  const double t_last = window.back().t_s;
  for (int i = static_cast<int>(window.size()) - 1; i >= 0; --i) {
    const FeatureFrame& f = window[i];
    if (t_last - f.t_s > window_s + 1e-9) break;
    if (static_cast<int>(kfs.size()) >= opt_.max_keyframes) break;
    if (!kfs.empty() && kfs.back().t_s - f.t_s < opt_.min_keyframe_dt_s - 1e-9) continue;
    if (!kfs.empty() && !(f.t_s < kfs.back().t_s)) continue;  // time must decrease going back
    kfs.push_back(f);
  }
  std::reverse(kfs.begin(), kfs.end());
  return kfs;
}

Eigen::MatrixXd DynamicInitializer::handoverCovariance(const Eigen::MatrixXd& P_window) const {
  // The window's marginal is optimistic (linearized, SfM and time-sync errors unmodelled):
  // inflate it, then add floors so that 1-2 s of data never claims more than that. Both keep a
  // joint covariance positive semidefinite.
  Eigen::MatrixXd P = opt_.covariance_inflation * P_window;
  Vec15 floor_var = Vec15::Zero();
  floor_var.segment<2>(kErrTheta).setConstant(opt_.min_roll_pitch_std_rad * opt_.min_roll_pitch_std_rad);
  floor_var.segment<3>(kErrVel).setConstant(opt_.min_vel_std_m_s * opt_.min_vel_std_m_s);
  floor_var.segment<3>(kErrBg).setConstant(opt_.min_bg_std_rad_s * opt_.min_bg_std_rad_s);
  floor_var.segment<3>(kErrBa).setConstant(opt_.min_ba_std_m_s2 * opt_.min_ba_std_m_s2);
  P.diagonal().head<15>() += floor_var;
  return 0.5 * (P + P.transpose());
}

bool DynamicInitializer::tryInitialize(const std::vector<FeatureFrame>& window, const ImuBuffer& imu,
                                       DynamicInitResult* out, std::string* why, double window_s) const {
  std::string tmp;
  std::string* w = why ? why : &tmp;
  if (!ok()) {
    *w = "dynamic init: invalid option " + options_error_;
    return false;
  }
  *out = DynamicInitResult();

  // Keyframes and IMU coverage.
  window_s = window_s > 0.0 ? std::min(window_s, opt_.max_window_s) : opt_.window_duration_s;
  const std::vector<FeatureFrame> kfs = selectKeyframes(window, window_s);
  const int n = static_cast<int>(kfs.size());
  if (n < 3 || kfs.back().t_s - kfs.front().t_s < opt_.min_window_s - 1e-9) {
    const double span = n ? kfs.back().t_s - kfs.front().t_s : 0.0;
    *w = fmt("dynamic init: window %.2f s < %.2f s", span, opt_.min_window_s);
    return false;
  }
  if (imu.empty() || imu.front().t_s > kfs.front().t_s || imu.back().t_s < kfs.back().t_s) {
    *w = fmt("dynamic init: IMU does not cover [%.3f, %.3f] s", kfs.front().t_s, kfs.back().t_s);
    return false;
  }
  out->keyframes = n;

  // 1. Up-to-scale SfM.
  auto t_stage = Clock::now();
  init::SfmOptions so;
  so.focal_px = opt_.focal_px;
  so.pixel_noise_px = opt_.pixel_noise_px;
  so.min_parallax_deg = opt_.min_parallax_deg;
  so.min_tracks = opt_.min_tracks;
  so.ransac_threshold_px = opt_.ransac_threshold_px;
  init::SfmResult sfm;
  const bool sfm_ok = init::solveSfm(kfs, so, &sfm, w);
  out->sfm_ms = msSince(t_stage);
  if (!sfm_ok) return false;
  out->sfm_ba_iterations = sfm.ba_iterations;
  out->parallax_deg = sfm.parallax_deg;
  out->sfm_reproj_rms_px = sfm.reproj_rms_px;
  out->landmarks = static_cast<int>(sfm.landmarks.size());
  if (out->landmarks < opt_.min_landmarks) {
    *w = "dynamic init: landmarks " + std::to_string(out->landmarks) + " < " + std::to_string(opt_.min_landmarks);
    return false;
  }
  if (sfm.reproj_rms_px > opt_.max_reproj_rms_px) {
    *w = fmt("dynamic init: SfM reprojection rms %.2f px > %.2f px", sfm.reproj_rms_px, opt_.max_reproj_rms_px);
    return false;
  }

  // 2. Pre-integration between keyframes (biases zero until estimated).
  t_stage = Clock::now();
  std::vector<ImuPreintegration> pre;
  for (int k = 0; k + 1 < n; ++k) {
    pre.emplace_back(opt_.imu_noise, Vec3::Zero(), Vec3::Zero());
    if (!ImuPreintegration::fromBuffer(imu, kfs[k].t_s, kfs[k + 1].t_s, opt_.imu_noise, Vec3::Zero(), Vec3::Zero(),
                                       &pre.back())) {
      *w = fmt("dynamic init: IMU pre-integration failed over [%.3f, %.3f] s", kfs[k].t_s, kfs[k + 1].t_s);
      return false;
    }
  }

  // 3. Gyro bias, velocities, gravity, scale (frame v = SfM reference camera).
  const Mat3 R_b_c = ex_.q_b_c.toRotationMatrix();
  std::vector<Mat3> R_v_b(n);
  std::vector<Vec3> pc(n);
  for (int k = 0; k < n; ++k) {
    R_v_b[k] = sfm.cams[k].R_w_c * R_b_c.transpose();
    pc[k] = sfm.cams[k].p_c_in_w;
  }
  init::AlignmentOptions ao;
  ao.gravity_norm_m_s2 = opt_.gravity_norm_m_s2;
  ao.gravity_norm_tolerance_m_s2 = opt_.gravity_norm_tolerance_m_s2;
  ao.max_scale_rel_std = opt_.max_scale_rel_std;
  ao.max_rotation_residual_deg = opt_.max_rotation_residual_deg;
  init::AlignmentResult al;
  if (!init::estimateGyroBias(R_v_b, &pre, ao, &al, w)) return false;
  out->rotation_residual_deg = al.rotation_residual_deg;
  const bool aligned = init::alignVelocityGravityScale(R_v_b, pc, ex_.p_c_in_b, pre, ao, &al, w);
  out->gravity_before_alignment = al.g_in_v_unconstrained;
  out->gravity_norm_before_alignment = al.g_in_v_unconstrained.norm();
  out->scale = al.scale;
  out->scale_rel_std = al.scale_rel_std;
  out->alignment_ms = msSince(t_stage);
  if (!aligned) return false;

  // 4. World frame: gravity along -z, yaw as it comes (the smallest rotation), origin at the last
  //    keyframe's body.
  const Vec3 g_w(0.0, 0.0, -opt_.gravity_norm_m_s2);
  const Mat3 R_w_v = Eigen::Quaterniond::FromTwoVectors(al.g_in_v, g_w).toRotationMatrix();
  std::vector<ImuState> states(n);
  for (int k = 0; k < n; ++k) {
    ImuState& s = states[k];
    s.t_s = kfs[k].t_s;
    s.q_w_b = Quaternion::fromRotationMatrix(R_w_v * R_v_b[k]);
    s.p_b_in_w = R_w_v * (al.scale * pc[k] - R_v_b[k] * ex_.p_c_in_b);
    s.v_b_in_w = R_w_v * al.v_b_in_v[k];
    s.bg_rad_s = al.bg_rad_s;
  }
  const Vec3 origin = states.back().p_b_in_w;
  for (ImuState& s : states) s.p_b_in_w -= origin;
  std::vector<init::SfmLandmark> lms = sfm.landmarks;
  for (init::SfmLandmark& l : lms) l.rho /= al.scale;

  // 5. Tightly-coupled window optimization.
  init::WindowOptimizerOptions wo;
  wo.focal_px = opt_.focal_px;
  wo.pixel_noise_px = opt_.pixel_noise_px;
  wo.max_iterations = opt_.max_iterations;
  wo.gravity_in_w = g_w;
  wo.gauge_yaw_std_rad = opt_.yaw_std_rad;
  wo.gauge_pos_std_m = opt_.position_std_m;
  wo.bg_prior_std_rad_s = opt_.bg_prior_std_rad_s;
  wo.ba_prior_std_m_s2 = opt_.ba_prior_std_m_s2;
  wo.window_covariance = opt_.keep_window;
  init::WindowOptimizerResult wr;
  t_stage = Clock::now();
  const bool window_ok = init::optimizeWindow(ex_, pre, wo, &states, &lms, &wr, w);
  out->window_ms = msSince(t_stage);
  if (!window_ok) return false;
  out->reproj_rms_px = wr.reproj_rms_px;
  out->reproj_max_px = wr.reproj_max_px;
  out->imu_chi2_per_dof = wr.imu_chi2_per_dof;
  out->optimizer_iterations = wr.lm.iterations;
  if (!states.back().allFinite()) {
    *w = "dynamic init: window optimization diverged";
    return false;
  }
  if (wr.reproj_rms_px > opt_.max_reproj_rms_px) {
    *w = fmt("dynamic init: reprojection rms %.2f px > %.2f px", wr.reproj_rms_px, opt_.max_reproj_rms_px);
    return false;
  }
  if (wr.imu_chi2_per_dof > opt_.max_imu_chi2_per_dof) {
    *w = fmt("dynamic init: IMU residual chi2/dof %.1f > %.1f", wr.imu_chi2_per_dof, opt_.max_imu_chi2_per_dof);
    return false;
  }

  // 6. Handover.
  out->window_states = states;
  out->state = states.back();
  if (opt_.keep_window) {
    out->P_window = handoverCovariance(wr.P_window);
    out->P = out->P_window.topLeftCorner<15, 15>();
  } else {
    out->P = handoverCovariance(wr.P_last);
  }
  w->clear();
  return true;
}

}  // namespace mono_msckf
