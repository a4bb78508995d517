// Hamilton quaternion and SO(3) helpers: the one place that fixes the rotation conventions.
//
// Conventions (used by every file of mono_msckf):
//  * Hamilton algebra: i*j = k, q = w + x i + y j + z k, stored w first.
//  * Frames in names: q_w_b / R_w_b rotate body-frame vectors into the world frame,
//    v_in_w = R_w_b * v_in_b. p_b_in_w is the body origin expressed in world.
//  * C_H (paper eq. 10) maps a unit quaternion to its rotation matrix and is a homomorphism:
//    C_H(p (x) q) = C_H(p) C_H(q), so R_w_c = R_w_b R_b_c  <=>  q_w_c = q_w_b (x) q_b_c.
//  * Rotation error is defined in the world frame (paper eq. 12-16, left perturbation):
//    q_true = dq (x) q_est,  dq ~ [1, dtheta/2],  R_true = (I + [dtheta x]) R_est.
//  * exp/log map between an axis-angle vector phi (rad) and a rotation: Exp(phi) rotates by
//    |phi| about phi/|phi| (anticlockwise), i.e. paper eq. 1.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mono_msckf {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// [v x]: skew(v) * u == v.cross(u)  (paper eq. 17).
inline Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0.0, -v.z(), v.y(),
       v.z(), 0.0, -v.x(),
       -v.y(), v.x(), 0.0;
  return m;
}

// Inverse of skew for a (nearly) skew-symmetric matrix; averages the two mirrored entries.
inline Vec3 vee(const Mat3& m) {
  return Vec3(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)) * 0.5;
}

// Unit Hamilton quaternion. Kept small and explicit so that each paper equation has a named line;
// Eigen::Quaterniond follows the same Hamilton convention and is used only at the edges.
class Quaternion {
 public:
  Quaternion() : w_(1.0), v_(Vec3::Zero()) {}
  Quaternion(double w, double x, double y, double z) : w_(w), v_(x, y, z) {}
  Quaternion(double w, const Vec3& v) : w_(w), v_(v) {}

  static Quaternion identity() { return Quaternion(); }
  // Exact exponential: rotation by |phi| rad about phi/|phi| (paper eq. 1 and 14).
  static Quaternion exp(const Vec3& phi);
  // Small-angle error quaternion [1, dtheta/2], normalized (paper eq. 15).
  static Quaternion fromSmallAngle(const Vec3& dtheta);
  // Inverse of C_H; robust for any proper rotation matrix (Shepperd's method).
  static Quaternion fromRotationMatrix(const Mat3& R);
  static Quaternion fromEigen(const Eigen::Quaterniond& q) { return Quaternion(q.w(), q.x(), q.y(), q.z()); }

  double w() const { return w_; }
  double x() const { return v_.x(); }
  double y() const { return v_.y(); }
  double z() const { return v_.z(); }
  const Vec3& vec() const { return v_; }

  // Hamilton product (this (x) rhs).
  Quaternion operator*(const Quaternion& rhs) const {
    return Quaternion(w_ * rhs.w_ - v_.dot(rhs.v_), w_ * rhs.v_ + rhs.w_ * v_ + v_.cross(rhs.v_));
  }
  Quaternion conjugate() const { return Quaternion(w_, -v_); }
  // For a unit quaternion the inverse is the conjugate.
  Quaternion inverse() const { return conjugate(); }
  double norm() const { return std::sqrt(w_ * w_ + v_.squaredNorm()); }
  Quaternion normalized() const;
  // Same rotation with w >= 0 (q and -q are one rotation).
  Quaternion canonical() const { return w_ < 0.0 ? Quaternion(-w_, -v_) : *this; }

  // C_H (paper eq. 10): the rotation matrix of this quaternion.
  Mat3 toRotationMatrix() const;
  // Log map: axis-angle phi with |phi| in [0, pi], exp(log(q)) == q up to sign.
  Vec3 log() const;
  // Rotates a vector: C_H(q) * v, without forming the matrix.
  Vec3 rotate(const Vec3& v) const {
    const Vec3 t = 2.0 * v_.cross(v);
    return v + w_ * t + v_.cross(t);
  }
  Eigen::Quaterniond toEigen() const { return Eigen::Quaterniond(w_, v_.x(), v_.y(), v_.z()); }
  bool allFinite() const { return std::isfinite(w_) && v_.allFinite(); }

 private:
  double w_;
  Vec3 v_;
};

// SO(3) exponential of an axis-angle vector (Rodrigues), and its logarithm.
Mat3 expSO3(const Vec3& phi);
Vec3 logSO3(const Mat3& R);
// Left Jacobian of SO(3): Exp(phi + d) ~= Exp(Jl(phi) d) Exp(phi).
Mat3 leftJacobianSO3(const Vec3& phi);
// Right Jacobian of SO(3): Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d); Jr(phi) = Jl(-phi).
inline Mat3 rightJacobianSO3(const Vec3& phi) { return leftJacobianSO3(-phi); }
// Re-orthonormalizes a nearly orthonormal matrix (nearest rotation, via quaternion).
Mat3 normalizeRotation(const Mat3& R);

// Angle (rad) of the rotation between two orientations, in [0, pi].
double angleBetween(const Quaternion& a, const Quaternion& b);

}  // namespace mono_msckf
