#include "support/trajectory.h"

namespace mono_msckf {
namespace test {

namespace {
testing_support::AnalyticTrajectory toAnalytic(const SinusoidTrajectoryParams& p) {
  testing_support::SinusoidParams pos, eul;
  pos.amplitude = p.amplitude_m;
  pos.omega_rad_s = p.omega_rad_s;
  pos.phase_rad = p.phase_rad;
  pos.offset = p.center;
  eul.amplitude = p.euler_amplitude_rad;
  eul.omega_rad_s = p.euler_omega_rad_s;
  eul.phase_rad = p.euler_phase_rad;
  eul.rate = Vec3(0.0, 0.0, p.yaw_rate_rad_s);
  return testing_support::AnalyticTrajectory(pos, eul);
}
}  // namespace

SinusoidTrajectory::SinusoidTrajectory(const SinusoidTrajectoryParams& p) : p_(p), analytic_(toAnalytic(p)) {}

TrajectorySample SinusoidTrajectory::at(double t) const {
  const testing_support::TrajectoryPoint tp = analytic_.at(t);
  TrajectorySample s;
  s.q_w_b = tp.q_w_b;
  s.p_b_in_w = tp.p_b_in_w;
  s.v_b_in_w = tp.v_b_in_w;
  s.a_in_w = tp.a_b_in_w;
  s.w_in_b = tp.omega_b;
  return s;
}

}  // namespace test
}  // namespace mono_msckf
