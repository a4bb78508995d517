#include "support/trajectory.h"

#include <cmath>

#include <Eigen/Geometry>

namespace mono_msckf {
namespace test {

Mat3 SinusoidTrajectory::rotation(double t) const {
  Vec3 e;
  for (int i = 0; i < 3; ++i) e(i) = p_.euler_amplitude_rad(i) * std::sin(p_.euler_omega_rad_s(i) * t + p_.euler_phase_rad(i));
  e(2) += p_.yaw_rate_rad_s * t;
  const Eigen::AngleAxisd rz(e(2), Vec3::UnitZ()), ry(e(1), Vec3::UnitY()), rx(e(0), Vec3::UnitX());
  return (rz * ry * rx).toRotationMatrix();
}

TrajectorySample SinusoidTrajectory::at(double t) const {
  TrajectorySample s;
  for (int i = 0; i < 3; ++i) {
    const double A = p_.amplitude_m(i), w = p_.omega_rad_s(i), ph = p_.phase_rad(i);
    s.p_b_in_w(i) = p_.center(i) + A * std::sin(w * t + ph);
    s.v_b_in_w(i) = A * w * std::cos(w * t + ph);
    s.a_in_w(i) = -A * w * w * std::sin(w * t + ph);
  }
  const Mat3 R = rotation(t);
  s.q_w_b = Quaternion::fromRotationMatrix(R);
  const double h = 1e-4;
  s.w_in_b = logSO3(rotation(t - h).transpose() * rotation(t + h)) / (2.0 * h);
  return s;
}

}  // namespace test
}  // namespace mono_msckf
