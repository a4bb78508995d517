// Dynamic initialization (initialization from motion, issue 10): when the vehicle does not start
// still, the IMU state is recovered from a ~1.5 s window of feature tracks and IMU samples:
//   keyframes -> up-to-scale SfM (init/sfm.h) -> gyroscope bias, velocities, gravity, scale
//   (init/vi_alignment.h) -> world frame (z up, yaw free, origin at the last keyframe) ->
//   tightly-coupled window optimization (init/window_optimizer.h) -> checks -> handover.
// The handed-over state is at the LAST frame of the window, with a 15x15 covariance in the
// filter's error order [dtheta (world), dv, dp, dbg, dba]: the window's marginal information,
// multiplied by covariance_inflation (linearization, unmodelled SfM errors) plus std floors (the
// window sees 1-2 s: it must not hand over more certainty than the filter can hold); yaw and
// position are the gauge (the world frame is defined at that frame): their std are
// yaw_std_rad and position_std_m, with the yaw-velocity correlation the window implies.
// Weak solutions are refused with a reason: "dynamic init: parallax 0.4° < 2°".
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/types/extrinsics.h"
#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/imu/imu_buffer.h"
#include "mono_msckf/core/imu/imu_types.h"
#include "mono_msckf/core/init/sfm.h"
#include "mono_msckf/core/init/vi_alignment.h"
#include "mono_msckf/core/init/window_optimizer.h"

namespace mono_msckf {

struct DynamicInitOptions {
  // Window and keyframes.
  double window_duration_s = 1.5;    // frames older than this before the last frame are ignored
  double max_window_s = 2.5;         // gentle motion (scale unobservable in window_duration_s): the
                                     //   caller may retry with a longer window, up to this
  double min_window_s = 1.0;         // the keyframes must span at least this
  double min_keyframe_dt_s = 0.1;    // keyframe spacing (a 20 Hz camera gives 10 Hz keyframes)
  int max_keyframes = 26;            // max_window_s at 10 Hz; validate() requires
                                     //   (max_keyframes - 1) * min_keyframe_dt_s >= max_window_s
  // Vision.
  double focal_px = 460.0;           // nominal focal length: pixel thresholds -> normalized units
  double pixel_noise_px = 1.0;
  double min_parallax_deg = 0.5;     // rotation-compensated, of the SfM reference pair (the slow
                                     //   EuRoC V2_01 take-off: 0.87 deg in 1.5 s; scale is checked apart)
  int min_tracks = 20;               // shared by the SfM reference pair
  int min_landmarks = 30;            // triangulated in the window
  double ransac_threshold_px = 3.0;  // ~3 pixel sigmas
  double max_reproj_rms_px = 2.0;    // after the window optimization
  // IMU and alignment.
  ImuNoise imu_noise;
  double gravity_norm_m_s2 = 9.81;
  double gravity_norm_tolerance_m_s2 = 0.8;
  double max_scale_rel_std = 0.15;   // linear alignment (its weights are conservative)
  double max_rotation_residual_deg = 1.0;
  double max_imu_chi2_per_dof = 10.0;   // whitened pre-integration residuals after optimization
  // Window optimization.
  int max_iterations = 15;
  double bg_prior_std_rad_s = 0.01;
  double ba_prior_std_m_s2 = 0.1;
  // Handover.
  double yaw_std_rad = 1e-4;            // unobservable: the world yaw is chosen here (as the static
                                        //   initializer: a gauge, not an uncertainty)
  double position_std_m = 1e-4;         // the origin is put at the last frame
  double covariance_inflation = 2.0;    // variance multiplier on the window's marginal
  double min_roll_pitch_std_rad = 0.0035;   // floors added (as variances) after inflation
  double min_vel_std_m_s = 0.02;
  double min_bg_std_rad_s = 5e-4;
  double min_ba_std_m_s2 = 0.02;
  // Keep the keyframes: the handover also carries their poses and the joint covariance
  // (DynamicInitResult::P_window), so the filter starts with them as clones and goes on with the
  // tracks seen at the last keyframe from their first window observation.
  bool keep_window = true;

  // Every bad value, one per line, each naming its key; empty when valid.
  std::string validate() const;
};
// Keys (under estimator/dynamic_) and checks of every field but the three the estimator fills from
// its own options (focal_px, imu_noise, gravity_norm_m_s2).
const OptionList<DynamicInitOptions>& dynamicInitOptionList();

struct DynamicInitResult {
  ImuState state;                       // at the last frame of the window
  Mat15 P = Mat15::Zero();              // [dtheta (world), dv, dp, dbg, dba]
  std::vector<ImuState> window_states;  // per keyframe, same world frame (last one == state)
  // keep_window: the joint covariance of [state (15, as P) | dtheta, dp of window_states 0..n-2],
  // inflated and floored as P; its information leaves out the tracks seen at the last keyframe
  // (window_optimizer.h), whose window observations the filter then uses. Empty otherwise.
  Eigen::MatrixXd P_window;
  double scale = 0.0;                   // metres per SfM unit (linear alignment)
  double scale_rel_std = 0.0;
  Vec3 gravity_before_alignment = Vec3::Zero();  // unconstrained estimate, SfM frame (m/s^2)
  double gravity_norm_before_alignment = 0.0;
  double parallax_deg = 0.0;
  int keyframes = 0;
  int landmarks = 0;
  double sfm_reproj_rms_px = 0.0;
  double reproj_rms_px = 0.0;           // after the window optimization
  double reproj_max_px = 0.0;
  double imu_chi2_per_dof = 0.0;
  double rotation_residual_deg = 0.0;   // camera vs gyro, after the gyro-bias fit
  int optimizer_iterations = 0;
  int sfm_ba_iterations = 0;
  // Wall time of the stages that ran (a refused attempt leaves the later ones at 0).
  double sfm_ms = 0.0;                  // keyframes, reference pair, poses, bundle adjustment
  double alignment_ms = 0.0;            // pre-integration, gyro bias, velocities / gravity / scale
  double window_ms = 0.0;               // tightly-coupled optimization and its marginal covariance
};

class DynamicInitializer {
 public:
  DynamicInitializer(const DynamicInitOptions& opt, const Extrinsics& extrinsics);
  const DynamicInitOptions& options() const { return opt_; }
  // The densities the pre-integration weighs the IMU with from the next attempt on (imu/imu_noise_meter.h).
  void setImuNoise(const ImuNoise& noise) { opt_.imu_noise = noise; }
  // Options valid (checked at construction); tryInitialize refuses otherwise.
  bool ok() const { return options_error_.empty(); }

  // window: the recent feature frames, oldest first; imu must cover them. On success out holds
  // the state at window.back().t_s; on refusal why says which check failed and by how much.
  // window_s (0: window_duration_s, at most max_window_s) is the span the keyframes are taken from.
  bool tryInitialize(const std::vector<FeatureFrame>& window, const ImuBuffer& imu, DynamicInitResult* out,
                     std::string* why, double window_s = 0.0) const;
  // True when a refusal was for too little excitation (the metric scale not observable), which a
  // longer window can cure.
  bool refusedForExcitation(const DynamicInitResult& r) const {
    return r.scale_rel_std > opt_.max_scale_rel_std || !std::isfinite(r.scale_rel_std);
  }

 private:
  std::vector<FeatureFrame> selectKeyframes(const std::vector<FeatureFrame>& window, double window_s) const;
  // Inflation and floors on the window's marginal (the first 15 rows and columns: the state at the
  // last frame); any further rows (kept keyframes) are inflated alike.
  Eigen::MatrixXd handoverCovariance(const Eigen::MatrixXd& P_window) const;

  DynamicInitOptions opt_;
  Extrinsics ex_;
  std::string options_error_;
};

}  // namespace mono_msckf
