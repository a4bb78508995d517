#include "mono_msckf/core/filter/augment.h"

#include <vector>

namespace mono_msckf {

void AccumulatedTransition::add(const Mat15& Phi_i, const Mat15& Q_i) {
  Mat15 tmp;
  tmp.noalias() = Phi_i * Phi;
  Phi = tmp;
  tmp.noalias() = Phi_i * Q * Phi_i.transpose();
  Q = tmp + Q_i;
}

bool propagateTo(const ImuPropagator& propagator, const ImuBuffer& imu, double t_s, FilterState* s,
                 std::string* why) {
  const double t0 = s->imu.t_s;
  if (t_s == t0) return true;
  if (t_s < t0) {
    if (why) *why = "propagation target is before the state time";
    return false;
  }
  // Thread-local scratch: no allocation per frame after the first.
  static thread_local std::vector<ImuSample> samples;
  if (!imu.between(t0, t_s, &samples)) {
    if (why) *why = "IMU buffer does not cover the interval to the image time";
    return false;
  }
  ImuState x = s->imu;
  AccumulatedTransition acc;
  Mat15 Phi, Q;
  for (std::size_t k = 0; k + 1 < samples.size(); ++k) {
    if (!(samples[k + 1].t_s > samples[k].t_s)) continue;  // interpolated end on a stored sample
    const StepStatus st = propagator.propagate(samples[k], samples[k + 1], &x, &Phi, &Q);
    if (!propagated(st)) {
      if (why) *why = toString(st);
      return false;
    }
    if (st == StepStatus::kBridgedLongStep && why) *why = toString(st);
    acc.add(Phi, Q);
  }
  x.t_s = t_s;
  if (s->use_fej) {
    // The composed Phi_v_theta = -[(v1 - v0 - g T) x] and Phi_p_theta = -[(p1 - p0 - v0 T - g T^2/2) x]
    // telescope over the steps; FEJ replaces the updated (v0, p0) by their predicted values, so
    // every transition is linearized at the same point and no spurious yaw information appears.
    const double T = t_s - t0;
    const Vec3 dv0 = s->imu.v_b_in_w - s->v_fej;
    const Vec3 dp0 = s->imu.p_b_in_w - s->p_fej;
    acc.Phi.block<3, 3>(kErrVel, kErrTheta) -= skew(dv0);
    acc.Phi.block<3, 3>(kErrPos, kErrTheta) -= skew(dp0 + dv0 * T);
  }
  s->imu = x;
  s->v_fej = x.v_b_in_w;
  s->p_fej = x.p_b_in_w;
  propagateCovariance(acc.Phi, acc.Q, &s->P);
  return true;
}

void augmentClone(std::uint64_t id, FilterState* s, const Vec3& omega_b) {
  const int n = s->dim();
  Clone c;
  c.id = id;
  c.t_s = s->imu.t_s;
  c.q_w_b = s->imu.q_w_b;
  c.p_b_in_w = s->imu.p_b_in_w;
  c.q_w_b_fej = c.q_w_b;
  c.p_b_in_w_fej = c.p_b_in_w;
  // J P (6 x n): rows dtheta (0..2) and dp (6..8) of the IMU block, plus the t_d column's share.
  Eigen::Matrix<double, 6, Eigen::Dynamic> JP(6, n);
  JP.topRows<3>() = s->P.middleRows<3>(kErrTheta);
  JP.bottomRows<3>() = s->P.middleRows<3>(kErrPos);
  Eigen::Matrix<double, 6, 1> d_pose_d_td = Eigen::Matrix<double, 6, 1>::Zero();
  if (s->estimate_time_offset) {
    d_pose_d_td << c.q_w_b.toRotationMatrix() * omega_b, s->imu.v_b_in_w;
    JP.noalias() += d_pose_d_td * s->P.row(s->timeOffsetIndex());
  }
  // J P J^T = (J P) J^T: the same column selection applied to J P.
  Eigen::Matrix<double, 6, 6> JPJt;
  JPJt.leftCols<3>() = JP.middleCols<3>(kErrTheta);
  JPJt.rightCols<3>() = JP.middleCols<3>(kErrPos);
  if (s->estimate_time_offset) JPJt.noalias() += JP.col(s->timeOffsetIndex()) * d_pose_d_td.transpose();
  s->P.conservativeResize(n + 6, n + 6);
  s->P.block(n, 0, 6, n) = JP;
  s->P.block(0, n, n, 6) = JP.transpose();
  s->P.block<6, 6>(n, n) = 0.5 * (JPJt + JPJt.transpose());
  s->clones.push_back(c);
}

}  // namespace mono_msckf
