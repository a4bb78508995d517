#include "support/analytic_trajectory.h"

#include <cmath>

namespace mono_msckf {
namespace testing_support {

namespace {
struct SineDerivatives {
  Vec3 f, df, ddf;
};
SineDerivatives evaluate(const SinusoidParams& s, double t) {
  SineDerivatives d;
  for (int i = 0; i < 3; ++i) {
    const double arg = s.omega_rad_s[i] * t + s.phase_rad[i];
    const double w = s.omega_rad_s[i];
    d.f[i] = s.offset[i] + s.rate[i] * t + s.amplitude[i] * std::sin(arg);
    d.df[i] = s.rate[i] + s.amplitude[i] * w * std::cos(arg);
    d.ddf[i] = -s.amplitude[i] * w * w * std::sin(arg);
  }
  return d;
}
Mat3 rotX(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 rotY(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Mat3 rotZ(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }
}  // namespace

AnalyticTrajectory::AnalyticTrajectory(const SinusoidParams& position, const SinusoidParams& euler,
                                       const Vec3& gravity_in_w)
    : position_(position), euler_(euler), gravity_(gravity_in_w) {}

AnalyticTrajectory AnalyticTrajectory::lively() {
  SinusoidParams pos;
  pos.amplitude = Vec3(2.0, 1.5, 0.6);
  pos.omega_rad_s = Vec3(0.9, 1.3, 1.7);
  pos.phase_rad = Vec3(0.0, 0.7, 1.9);
  pos.offset = Vec3(0.0, 0.0, 1.5);
  SinusoidParams eul;
  eul.amplitude = Vec3(0.35, 0.3, 1.2);
  eul.omega_rad_s = Vec3(2.1, 1.7, 1.5);
  eul.phase_rad = Vec3(0.3, 1.1, 0.0);
  return AnalyticTrajectory(pos, eul);
}

TrajectoryPoint AnalyticTrajectory::at(double t) const {
  const SineDerivatives p = evaluate(position_, t);
  const SineDerivatives e = evaluate(euler_, t);
  const Mat3 Rx = rotX(e.f.x()), Ry = rotY(e.f.y()), Rz = rotZ(e.f.z());
  const Mat3 R_w_b = Rz * Ry * Rx;
  TrajectoryPoint out;
  out.t_s = t;
  out.q_w_b = Quaternion::fromRotationMatrix(R_w_b);
  out.p_b_in_w = p.f;
  out.v_b_in_w = p.df;
  out.a_b_in_w = p.ddf;
  // R^T dR/dt = [w_b x] with w_b = (Ry Rx)^T e_z dyaw + Rx^T e_y dpitch + e_x droll.
  out.omega_b = (Ry * Rx).transpose() * Vec3::UnitZ() * e.df.z() + Rx.transpose() * Vec3::UnitY() * e.df.y() +
                Vec3::UnitX() * e.df.x();
  out.specific_force_b = R_w_b.transpose() * (p.ddf - gravity_);
  return out;
}

ImuSample AnalyticTrajectory::imu(double t) const {
  const TrajectoryPoint tp = at(t);
  ImuSample s;
  s.t_s = t;
  s.gyro_rad_s = tp.omega_b;
  s.accel_m_s2 = tp.specific_force_b;
  return s;
}

ImuState AnalyticTrajectory::state(double t) const {
  const TrajectoryPoint tp = at(t);
  ImuState s;
  s.t_s = t;
  s.q_w_b = tp.q_w_b;
  s.v_b_in_w = tp.v_b_in_w;
  s.p_b_in_w = tp.p_b_in_w;
  return s;
}

}  // namespace testing_support
}  // namespace mono_msckf
