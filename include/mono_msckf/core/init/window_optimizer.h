// Tightly-coupled optimization of the initialization window (Yang & Shen report, sections 3-4):
// per keyframe the full IMU state, per landmark its inverse depth in the anchor camera, with
//  - pre-integration factors between consecutive keyframes (15 rows: rotation, velocity,
//    position, bias random walk; whitened by the pre-integration covariance),
//  - reprojection factors (Huber), in normalized coordinates whitened by the pixel noise,
//  - priors: the gauge (position and yaw of the LAST keyframe, which is where the filter starts:
//    the world frame is defined there) and weak bias priors on the first keyframe.
// Solved by dense Levenberg-Marquardt. The marginal covariance of the last keyframe's state is the
// corresponding block of the inverse information matrix, in the filter's error order
// [dtheta (world), dv, dp, dbg, dba]; because the gauge is fixed at the last keyframe, its yaw and
// position std are those of the gauge prior, and its yaw-velocity correlation is the right one.
#pragma once

#include <string>
#include <vector>

#include "mono_msckf/core/types/extrinsics.h"
#include "mono_msckf/core/imu/preintegration.h"
#include "mono_msckf/core/init/dense_lm.h"
#include "mono_msckf/core/init/sfm.h"

namespace mono_msckf {
namespace init {

struct WindowOptimizerOptions {
  double focal_px = 460.0;
  double pixel_noise_px = 1.0;
  double huber_px = 2.0;
  int max_iterations = 15;
  Vec3 gravity_in_w = Vec3(0.0, 0.0, -9.81);
  double gauge_yaw_std_rad = 0.1;     // yaw of the last keyframe (unobservable)
  double gauge_pos_std_m = 1e-4;      // position of the last keyframe (the origin)
  double bg_prior_std_rad_s = 0.01;   // around zero, first keyframe
  double ba_prior_std_m_s2 = 0.1;
  // Also the joint covariance of the window (P_window below), for a handover that keeps the
  // keyframes as filter clones.
  bool window_covariance = false;
};

struct WindowOptimizerResult {
  LmSummary lm;
  double reproj_rms_px = 0.0;
  double reproj_max_px = 0.0;
  int observations = 0;
  double imu_chi2_per_dof = 0.0;   // whitened pre-integration residuals (15 per interval)
  Mat15 P_last = Mat15::Zero();
  // With window_covariance: the joint covariance of [last keyframe's state (15) | dtheta, dp of
  // keyframes 0..n-2 (6 each)], from the information of the IMU factors, the priors and the
  // landmarks NOT seen in the last keyframe. The tracks seen there go on in the filter, which will
  // use their window observations at these clones: left out here, each observation counts once.
  // P_last is then its top-left block.
  Eigen::MatrixXd P_window;
};

// The residual of one pre-integration factor (15: [rotation, velocity, position, dbg, dba]).
Vec15 preintegrationResidual(const ImuPreintegration& p, const ImuState& s_i, const ImuState& s_j,
                             const Vec3& gravity_in_w);

// Optimizes states (one per keyframe, pre[k] between k and k+1) and the landmarks' inverse depths
// (metric) in place. False when the information matrix cannot be inverted.
bool optimizeWindow(const Extrinsics& ex, const std::vector<ImuPreintegration>& pre,
                    const WindowOptimizerOptions& opt, std::vector<ImuState>* states,
                    std::vector<SfmLandmark>* landmarks, WindowOptimizerResult* out, std::string* why);

}  // namespace init
}  // namespace mono_msckf
