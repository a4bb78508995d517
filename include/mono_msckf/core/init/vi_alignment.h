// Visual-inertial alignment of an up-to-scale SfM window (Yang & Shen report; the linear
// initialization of VINS): with keyframe body orientations R_v_bk from SfM and the IMU
// pre-integration between consecutive keyframes,
//  1. gyroscope bias: the relative rotations R_v_bk^T R_v_bk+1 vs the pre-integrated dR(bg),
//     linearized through dR_dbg (one 3x3 solve);
//  2. velocities, gravity and metric scale by weighted linear least squares: for each interval
//       R_v_bk dp_k = s (pc_k+1 - pc_k) - (R_v_bk+1 - R_v_bk) p_c_in_b - v_k dt - g dt^2 / 2
//       R_v_bk dv_k = v_k+1 - v_k - g dt
//     (pc: up-to-scale camera positions, v and g in frame v, p_b = s pc - R_v_b p_c_in_b);
//  3. gravity refined on its sphere |g| = G (two tangent unknowns, relinearized a few times).
// The scale's standard deviation from the same least squares measures the excitation: at constant
// velocity the scale column is a combination of the velocity columns and its std blows up.
// The accelerometer bias is left at zero here (the window optimization estimates it).
#pragma once

#include <string>
#include <vector>

#include "mono_msckf/core/imu/preintegration.h"

namespace mono_msckf {
namespace init {

struct AlignmentOptions {
  double gravity_norm_m_s2 = 9.81;
  double gravity_norm_tolerance_m_s2 = 0.8;   // of the unconstrained solution
  double max_scale_rel_std = 0.15;           // excitation: relative std of the scale
  double max_rotation_residual_deg = 1.0;    // camera vs gyro rotations after the bias fit
  double max_gyro_bias_rad_s = 0.1;
  double sfm_position_std = 0.002;           // SfM camera position error, weights (SfM units: the
                                             // reference baseline is 1, so 0.2 % of it)
  double unmodeled_accel_std_m_s2 = 0.1;     // accelerometer bias not modelled here, weights
  int gravity_refine_iterations = 4;
};

struct AlignmentResult {
  Vec3 bg_rad_s = Vec3::Zero();
  double rotation_residual_deg = 0.0;     // RMS, after the bias fit
  std::vector<Vec3> v_b_in_v;             // per keyframe
  Vec3 g_in_v = Vec3::Zero();             // refined, |g| = G
  Vec3 g_in_v_unconstrained = Vec3::Zero();  // before the sphere refinement
  double scale = 0.0;                     // metres per SfM unit
  double scale_rel_std = 0.0;
  double residual_chi2_per_dof = 0.0;
};

// R_v_b[k]: body orientation of keyframe k in frame v; pre[k]: pre-integration k -> k+1, which is
// re-propagated with the estimated bias (accelerometer bias zero). False with why if the fitted
// bias or the remaining rotation mismatch is implausible.
bool estimateGyroBias(const std::vector<Mat3>& R_v_b, std::vector<ImuPreintegration>* pre,
                      const AlignmentOptions& opt, AlignmentResult* out, std::string* why);

// Steps 2 and 3; pc_in_v[k]: up-to-scale camera position of keyframe k.
bool alignVelocityGravityScale(const std::vector<Mat3>& R_v_b, const std::vector<Vec3>& pc_in_v,
                               const Vec3& p_c_in_b, const std::vector<ImuPreintegration>& pre,
                               const AlignmentOptions& opt, AlignmentResult* out, std::string* why);

}  // namespace init
}  // namespace mono_msckf
