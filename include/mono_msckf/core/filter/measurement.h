// Camera measurement model of one feature in one clone and its Jacobians (paper 6.1).
//
// z = pi(p_in_c), pi([x y z]) = [x/z, y/z] (undistorted normalized coordinates), with
//   p_in_b = R_w_b^T (p_f_in_w - p_b_in_w),   p_in_c = R_b_c^T (p_in_b - p_c_in_b).
// Error conventions (filter/state.h): world-frame dtheta for the clone, body-frame dtheta_bc for
// R_b_c, additive for positions. With R_true = (I + [dtheta x]) R_est:
//   d p_in_c / d dtheta_clone = R_b_c^T R_w_b^T [(p_f - p_b) x]
//   d p_in_c / d dp_clone     = -R_b_c^T R_w_b^T
//   d p_in_c / d dtheta_bc    = R_b_c^T [(p_in_b - p_c_in_b) x]
//   d p_in_c / d dp_c_in_b    = -R_b_c^T
//   d p_in_c / d p_f          =  R_b_c^T R_w_b^T
//
// Intrinsics (online calibration): the measurement is the raw pixel px; it enters as its
// undistortion z = u(px; theta) under the current calibration theta (camera/camera_model.h), so the
// residual z - pi(p_in_c) also depends on theta. From px = distort(u; theta) at fixed px,
// d u / d theta = -(d px/d u)^-1 d px/d theta, and with theta_true = theta + dtheta the residual's
// Jacobian is H_theta = (d px/d u)^-1 d px/d theta: the pixel model whitened by (d px/d u)^-1, which
// keeps the isotropic normalized noise sigma_px / f of the fixed-calibration case.
#pragma once

#include <Eigen/Core>

#include "mono_msckf/core/filter/state.h"

namespace mono_msckf {

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat26 = Eigen::Matrix<double, 2, 6>;

struct ObservationJacobian {
  Eigen::Vector2d residual;   // z - h(x)
  Mat26 H_clone;              // wrt [dtheta, dp] of the clone
  Mat26 H_extrinsic;          // wrt [dtheta_bc, dp_c_in_b]
  Mat23 H_feature;            // wrt p_f_in_w
  double depth_m = 0.0;       // z of the point in the camera
};

// Predicts the observation z of p_f_in_w in clone c; false if the point is not in front (depth
// below 1e-6 m), in which case nothing is written.
bool observe(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w, const Eigen::Vector2d& z,
             ObservationJacobian* out);

// FEJ variant: residual and depth_m at clone c, Jacobians at the clone's first estimate (q_w_b_fej,
// p_b_in_w_fej). p_f_lin (if given): the point's own linearization point, a landmark's first
// estimate; the Jacobians are then scaled by (depth at the first estimates) / (current depth).
// Why the scale: each row is J_pi(p_in_c) M, and J_pi carries 1 / depth. A SLAM point's first depth
// can be decimetres off its current one, while the intrinsic columns are taken at the current
// estimate. At the stale depth the lever arm's optical-axis column (u/z, v/z) lost its ratio to the
// focal-length column (u, v), a near-degenerate pair, and the lever arm drifted along the optical
// axis (README, Camera intrinsics online). A scalar keeps every relation between the columns, so
// H N = 0 still holds for the unobservable directions N (global position, yaw) of the first estimates.
// An MSCKF feature (no p_f_lin) is re-triangulated at the current clones and stays unscaled: scaled
// too, slow motion moved the tangential distortion beyond its prior std (weak-excitation test).
bool observeFej(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w, const Eigen::Vector2d& z,
                ObservationJacobian* out, const Vec3* p_f_lin = nullptr);

// H_theta above at the undistorted observation uv (columns beyond camera.numParameters() are zero).
Mat28 intrinsicJacobian(const CameraModel& camera, const Eigen::Vector2d& uv);

// Whitening of one observation's two rows (filter/update.h, buildProjectedFeature): W = (d px/d u) / f
// at the predicted projection, f the mean focal length; *H_theta_w = (d px/d theta) / f, the
// intrinsics Jacobian of the whitened rows. False (nothing written) without a lens model
// (s.camera has no resolution): the rows stay as they are.
bool observationWhitening(const FilterState& s, const Eigen::Vector2d& predicted, Eigen::Matrix2d* W,
                          Mat28* H_theta_w);

// h(x) only (no Jacobians): used by numerical-differentiation tests and reprojection checks.
bool project(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w, Eigen::Vector2d* uv);

}  // namespace mono_msckf
