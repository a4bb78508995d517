// Reprojection of a landmark parameterized by its inverse depth along the bearing of its first
// (anchor) observation, with analytic Jacobians. One parameter per landmark keeps the initializer's
// dense normal equations small, and the anchor observation is exact by construction (not a residual).
// Camera pose perturbations are world-frame (left) like the filter's: R <- Exp(dtheta) R, p <- p + dp,
// ordered [dtheta, dp].
#pragma once

#include <Eigen/Core>

#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {
namespace init {

using Vec2 = Eigen::Vector2d;

struct CameraPose {
  Mat3 R_w_c = Mat3::Identity();
  Vec3 p_c_in_w = Vec3::Zero();
};

struct InvDepthReprojection {
  Vec2 r = Vec2::Zero();                               // predicted - observed, normalized coords
  Eigen::Matrix<double, 2, 6> J_anchor = Eigen::Matrix<double, 2, 6>::Zero();
  Eigen::Matrix<double, 2, 6> J_target = Eigen::Matrix<double, 2, 6>::Zero();
  Vec2 J_rho = Vec2::Zero();
  double depth_in_target = 0.0;
};

// The point X = p_a + R_a [uv_a, 1] / rho seen from the target camera. False (out untouched beyond
// the depth) when the point is behind or too close to the target camera.
bool reprojectInvDepth(const CameraPose& anchor, const Vec2& uv_anchor, double rho, const CameraPose& target,
                       const Vec2& uv_obs, InvDepthReprojection* out, bool jacobians = true);

// Point in the world from anchor pose, bearing and inverse depth.
Vec3 invDepthToPoint(const CameraPose& anchor, const Vec2& uv_anchor, double rho);

// Camera pose from a body pose and the extrinsics (R_b_c, p_c_in_b), and the 6x6 Jacobian of the
// camera perturbation [dtheta_c, dp_c] w.r.t. the body perturbation [dtheta_b, dp_b] (both left).
CameraPose cameraFromBody(const Mat3& R_w_b, const Vec3& p_b_in_w, const Mat3& R_b_c, const Vec3& p_c_in_b);
Eigen::Matrix<double, 6, 6> cameraWrtBody(const Mat3& R_w_b, const Vec3& p_c_in_b);

}  // namespace init
}  // namespace mono_msckf
