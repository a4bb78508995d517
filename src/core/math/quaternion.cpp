#include "mono_msckf/core/math/quaternion.h"

#include <cmath>

namespace mono_msckf {

namespace {
// Below this angle the series expansions are used: they are exact to double precision there
// and avoid dividing by a vanishing norm.
constexpr double kSmallAngle = 1e-7;
}  // namespace

Quaternion Quaternion::exp(const Vec3& phi) {
  const double angle = phi.norm();
  if (angle < kSmallAngle) {
    return Quaternion(1.0, 0.5 * phi).normalized();
  }
  const double half = 0.5 * angle;
  return Quaternion(std::cos(half), phi * (std::sin(half) / angle));
}

Quaternion Quaternion::fromSmallAngle(const Vec3& dtheta) {
  return Quaternion(1.0, 0.5 * dtheta).normalized();
}

Quaternion Quaternion::normalized() const {
  const double n = norm();
  return Quaternion(w_ / n, v_ / n);
}

Mat3 Quaternion::toRotationMatrix() const {
  const double q0 = w_, q1 = v_.x(), q2 = v_.y(), q3 = v_.z();
  Mat3 R;
  R << q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
       2.0 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2.0 * (q2 * q3 - q0 * q1),
       2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3;
  return R;
}

Quaternion Quaternion::fromRotationMatrix(const Mat3& R) {
  // Shepperd: pick the largest of (w, x, y, z) to divide by, for numerical stability.
  const double tr = R.trace();
  double w, x, y, z;
  if (tr > R(0, 0) && tr > R(1, 1) && tr > R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + tr);
    w = 0.25 * s;
    x = (R(2, 1) - R(1, 2)) / s;
    y = (R(0, 2) - R(2, 0)) / s;
    z = (R(1, 0) - R(0, 1)) / s;
  } else if (R(0, 0) > R(1, 1) && R(0, 0) > R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + R(0, 0) - R(1, 1) - R(2, 2));
    w = (R(2, 1) - R(1, 2)) / s;
    x = 0.25 * s;
    y = (R(0, 1) + R(1, 0)) / s;
    z = (R(0, 2) + R(2, 0)) / s;
  } else if (R(1, 1) > R(2, 2)) {
    const double s = 2.0 * std::sqrt(1.0 + R(1, 1) - R(0, 0) - R(2, 2));
    w = (R(0, 2) - R(2, 0)) / s;
    x = (R(0, 1) + R(1, 0)) / s;
    y = 0.25 * s;
    z = (R(1, 2) + R(2, 1)) / s;
  } else {
    const double s = 2.0 * std::sqrt(1.0 + R(2, 2) - R(0, 0) - R(1, 1));
    w = (R(1, 0) - R(0, 1)) / s;
    x = (R(0, 2) + R(2, 0)) / s;
    y = (R(1, 2) + R(2, 1)) / s;
    z = 0.25 * s;
  }
  return Quaternion(w, x, y, z).normalized().canonical();
}

Vec3 Quaternion::log() const {
  const Quaternion q = canonical();
  const double vn = q.v_.norm();
  if (vn < kSmallAngle) {
    // sin(a/2) ~ a/2: phi = 2 v / w to first order.
    return 2.0 * q.v_ / q.w_;
  }
  const double angle = 2.0 * std::atan2(vn, q.w_);
  return q.v_ * (angle / vn);
}

Mat3 expSO3(const Vec3& phi) {
  const double angle = phi.norm();
  const Mat3 K = skew(phi);
  if (angle < kSmallAngle) {
    return Mat3::Identity() + K + 0.5 * K * K;
  }
  return Mat3::Identity() + (std::sin(angle) / angle) * K +
         ((1.0 - std::cos(angle)) / (angle * angle)) * K * K;
}

Vec3 logSO3(const Mat3& R) { return Quaternion::fromRotationMatrix(R).log(); }

Mat3 leftJacobianSO3(const Vec3& phi) {
  const double angle = phi.norm();
  const Mat3 K = skew(phi);
  if (angle < 1e-5) {
    return Mat3::Identity() + 0.5 * K + K * K / 6.0;
  }
  const double a2 = angle * angle;
  return Mat3::Identity() + ((1.0 - std::cos(angle)) / a2) * K +
         ((angle - std::sin(angle)) / (a2 * angle)) * K * K;
}

Mat3 normalizeRotation(const Mat3& R) { return Quaternion::fromRotationMatrix(R).toRotationMatrix(); }

double angleBetween(const Quaternion& a, const Quaternion& b) {
  return (a * b.inverse()).log().norm();
}

}  // namespace mono_msckf
