#include "mono_msckf/core/init/reprojection.h"

namespace mono_msckf {
namespace init {

namespace {
constexpr double kMinDepthM = 1e-3;  // in units of the problem (SfM scale or metres)
}

Vec3 invDepthToPoint(const CameraPose& anchor, const Vec2& uv_anchor, double rho) {
  return anchor.p_c_in_w + anchor.R_w_c * Vec3(uv_anchor.x(), uv_anchor.y(), 1.0) / rho;
}

bool reprojectInvDepth(const CameraPose& anchor, const Vec2& uv_anchor, double rho, const CameraPose& target,
                       const Vec2& uv_obs, InvDepthReprojection* out, bool jacobians) {
  const Vec3 f_in_w = anchor.R_w_c * Vec3(uv_anchor.x(), uv_anchor.y(), 1.0);
  const Vec3 X = anchor.p_c_in_w + f_in_w / rho;
  const Vec3 d = X - target.p_c_in_w;
  const Vec3 Y = target.R_w_c.transpose() * d;
  out->depth_in_target = Y.z();
  if (!(Y.z() > kMinDepthM) || !(rho > 0.0)) return false;
  const double iz = 1.0 / Y.z();
  out->r = Vec2(Y.x() * iz, Y.y() * iz) - uv_obs;
  if (!jacobians) return true;
  Eigen::Matrix<double, 2, 3> duv_dY;
  duv_dY << iz, 0.0, -Y.x() * iz * iz, 0.0, iz, -Y.y() * iz * iz;
  const Eigen::Matrix<double, 2, 3> duv_dX = duv_dY * target.R_w_c.transpose();
  // X moves with the anchor rotation through the ray, and with the anchor position one to one.
  out->J_anchor.leftCols<3>() = -duv_dX * skew(f_in_w / rho);
  out->J_anchor.rightCols<3>() = duv_dX;
  out->J_rho = -duv_dX * f_in_w / (rho * rho);
  // Y = R_t^T (X - p_t); R_t <- Exp(a) R_t gives dY = R_t^T [d]x a.
  out->J_target.leftCols<3>() = duv_dX * skew(d);
  out->J_target.rightCols<3>() = -duv_dX;
  return true;
}

CameraPose cameraFromBody(const Mat3& R_w_b, const Vec3& p_b_in_w, const Mat3& R_b_c, const Vec3& p_c_in_b) {
  CameraPose c;
  c.R_w_c = R_w_b * R_b_c;
  c.p_c_in_w = p_b_in_w + R_w_b * p_c_in_b;
  return c;
}

Eigen::Matrix<double, 6, 6> cameraWrtBody(const Mat3& R_w_b, const Vec3& p_c_in_b) {
  // R_w_c = R_w_b R_b_c inherits the left perturbation; p_c = p_b + R_w_b p_c_in_b moves by
  // dtheta x (R_w_b p_c_in_b) = -[R_w_b p_c_in_b]x dtheta.
  Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Identity();
  M.block<3, 3>(3, 0) = -skew(R_w_b * p_c_in_b);
  return M;
}

}  // namespace init
}  // namespace mono_msckf
