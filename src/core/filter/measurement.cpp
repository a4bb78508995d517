#include "mono_msckf/core/filter/measurement.h"

#include <Eigen/LU>

namespace mono_msckf {

namespace {
constexpr double kMinDepth = 1e-6;

Vec3 pointInCamera(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w) {
  const Vec3 p_in_b = c.q_w_b.conjugate().rotate(p_f_in_w - c.p_b_in_w);
  return e.q_b_c.conjugate().rotate(p_in_b - e.p_c_in_b);
}
}

bool project(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w, Eigen::Vector2d* uv) {
  const Vec3 p_in_c = pointInCamera(c, e, p_f_in_w);
  if (!(p_in_c.z() > kMinDepth)) return false;
  *uv = p_in_c.head<2>() / p_in_c.z();
  return true;
}

bool observe(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w, const Eigen::Vector2d& z,
             ObservationJacobian* out) {
  const Mat3 R_b_w = c.q_w_b.toRotationMatrix().transpose();
  const Mat3 R_c_b = e.q_b_c.toRotationMatrix().transpose();
  const Vec3 d = p_f_in_w - c.p_b_in_w;
  const Vec3 p_in_b = R_b_w * d;
  const Vec3 p_in_c = R_c_b * (p_in_b - e.p_c_in_b);
  if (!(p_in_c.z() > kMinDepth)) return false;
  const double iz = 1.0 / p_in_c.z();
  const double u = p_in_c.x() * iz, v = p_in_c.y() * iz;
  Mat23 J_pi;
  J_pi << iz, 0.0, -u * iz, 0.0, iz, -v * iz;
  const Mat3 R_c_w = R_c_b * R_b_w;
  const Mat23 J_w = J_pi * R_c_w;  // d z / d p_f
  out->residual = z - Eigen::Vector2d(u, v);
  out->H_feature = J_w;
  out->H_clone.leftCols<3>() = J_w * skew(d);
  out->H_clone.rightCols<3>() = -J_w;
  const Mat23 J_b = J_pi * R_c_b;
  out->H_extrinsic.leftCols<3>() = J_b * skew(p_in_b - e.p_c_in_b);
  out->H_extrinsic.rightCols<3>() = -J_b;
  out->depth_m = p_in_c.z();
  return true;
}

Mat28 intrinsicJacobian(const CameraModel& camera, const Eigen::Vector2d& uv) {
  Eigen::Matrix2d J_px_uv;
  camera.distort(uv, &J_px_uv);
  return J_px_uv.inverse() * camera.parameterJacobian(uv);
}

bool observationWhitening(const FilterState& s, const Eigen::Vector2d& predicted, Eigen::Matrix2d* W,
                          Mat28* H_theta_w) {
  if (s.camera.width() <= 0) return false;
  const double inv_f = 2.0 / (s.camera.fx() + s.camera.fy());
  Eigen::Matrix2d J_px_uv;
  s.camera.distort(predicted, &J_px_uv);
  *W = inv_f * J_px_uv;
  *H_theta_w = inv_f * s.camera.parameterJacobian(predicted);
  return true;
}

bool observeFej(const Clone& c, const Extrinsics& e, const Vec3& p_f_in_w, const Eigen::Vector2d& z,
                ObservationJacobian* out, const Vec3* p_f_lin) {
  const Vec3 p_in_c = pointInCamera(c, e, p_f_in_w);
  if (!(p_in_c.z() > kMinDepth)) return false;
  Clone lin = c;
  lin.q_w_b = c.q_w_b_fej;
  lin.p_b_in_w = c.p_b_in_w_fej;
  if (!observe(lin, e, p_f_lin ? *p_f_lin : p_f_in_w, z, out)) return false;
  if (p_f_lin) {
    // One scalar keeps H N = 0 for the unobservable directions N of the first estimates, and gives
    // the projection the sensitivity of the point's current depth (header).
    const double to_current_depth = out->depth_m / p_in_c.z();
    out->H_clone *= to_current_depth;
    out->H_extrinsic *= to_current_depth;
    out->H_feature *= to_current_depth;
  }
  out->residual = z - p_in_c.head<2>() / p_in_c.z();
  out->depth_m = p_in_c.z();
  return true;
}

}  // namespace mono_msckf
