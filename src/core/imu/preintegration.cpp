#include "mono_msckf/core/imu/preintegration.h"

#include <utility>

namespace mono_msckf {

namespace {

using Mat96 = Eigen::Matrix<double, 9, 6>;

// Blocks of the 9-dim measurement error [dtheta, dv, dp] and of the 6-dim input error [rate, force]
// (a bias error and a noise enter the same way, so one input matrix serves both).
constexpr int kTh = 0;
constexpr int kV = 3;
constexpr int kP = 6;
constexpr int kInRate = 0;
constexpr int kInForce = 3;

// First-order model of one midpoint step around its nominal:
//   err_{k+1} = A err_k + B [rate error; force error],
// where rate error = dbg + n_g and force error = dba + n_a (true = measured - bias - noise).
struct StepLinearization {
  Mat9 A = Mat9::Identity();
  Mat96 B = Mat96::Zero();
};

// R_bi_bk, R_bi_bk1: the pre-integrated rotation before and after the step; R_bk_bk1 = Exp(phi).
StepLinearization linearizeStep(const Mat3& R_bi_bk, const Mat3& R_bi_bk1, const Mat3& R_bk_bk1,
                                const Vec3& phi, const Vec3& force_k, const Vec3& force_k1, double dt) {
  const double dt2 = dt * dt;
  // Right perturbation: R Exp(th) Exp(phi - e dt) = R Exp(phi) Exp(R_bk_bk1^T th - Jr(phi) e dt).
  const Mat3 th_th = R_bk_bk1.transpose();
  const Mat3 th_rate = -rightJacobianSO3(phi) * dt;
  // Midpoint force in b_i, 0.5 (R_bi_bk f_k + R_bi_bk1 f_k1): each rotation error tilts its term
  // by -R [f x] th, and the end rotation also carries this step's rate error.
  const Mat3 tilt_k = R_bi_bk * skew(force_k);
  const Mat3 tilt_k1 = R_bi_bk1 * skew(force_k1);
  const Mat3 mid_th = -0.5 * (tilt_k + tilt_k1 * th_th);
  const Mat3 mid_rate = -0.5 * tilt_k1 * th_rate;
  const Mat3 mid_force = -0.5 * (R_bi_bk + R_bi_bk1);

  StepLinearization lin;
  lin.A.block<3, 3>(kTh, kTh) = th_th;
  lin.A.block<3, 3>(kV, kTh) = mid_th * dt;
  lin.A.block<3, 3>(kP, kTh) = 0.5 * mid_th * dt2;
  lin.A.block<3, 3>(kP, kV) = Mat3::Identity() * dt;
  lin.B.block<3, 3>(kTh, kInRate) = th_rate;
  lin.B.block<3, 3>(kV, kInRate) = mid_rate * dt;
  lin.B.block<3, 3>(kV, kInForce) = mid_force * dt;
  lin.B.block<3, 3>(kP, kInRate) = 0.5 * mid_rate * dt2;
  lin.B.block<3, 3>(kP, kInForce) = 0.5 * mid_force * dt2;
  return lin;
}

}  // namespace

ImuPreintegration::ImuPreintegration(const ImuNoise& noise, const Vec3& bg_lin, const Vec3& ba_lin)
    : noise_(noise) {
  reset(bg_lin, ba_lin);
}

void ImuPreintegration::reset(const Vec3& bg_lin, const Vec3& ba_lin) {
  bg_lin_ = bg_lin;
  ba_lin_ = ba_lin;
  samples_.clear();
  dt_s_ = 0.0;
  dR_.setIdentity();
  dv_.setZero();
  dp_.setZero();
  dR_dbg_.setZero();
  dv_dbg_.setZero();
  dv_dba_.setZero();
  dp_dbg_.setZero();
  dp_dba_.setZero();
  cov_.setZero();
}

bool ImuPreintegration::addSample(const ImuSample& s) {
  if (!s.allFinite()) return false;
  if (!samples_.empty()) {
    if (!(s.t_s > samples_.back().t_s)) return false;
    integrateInterval(samples_.back(), s);
  }
  samples_.push_back(s);
  return true;
}

void ImuPreintegration::integrateInterval(const ImuSample& a, const ImuSample& b) {
  const double dt = b.t_s - a.t_s;
  const Vec3 phi = (0.5 * (a.gyro_rad_s + b.gyro_rad_s) - bg_lin_) * dt;
  const Vec3 force_a = a.accel_m_s2 - ba_lin_;
  const Vec3 force_b = b.accel_m_s2 - ba_lin_;
  const Mat3 R_bk_bk1 = expSO3(phi);
  // Re-orthonormalized every step: a product of thousands of matrices would drift off SO(3).
  const Mat3 R_bi_bk1 = normalizeRotation(dR_ * R_bk_bk1);
  const Vec3 force_mid_in_bi = 0.5 * (dR_ * force_a + R_bi_bk1 * force_b);

  const StepLinearization lin = linearizeStep(dR_, R_bi_bk1, R_bk_bk1, phi, force_a, force_b, dt);

  Mat96 J;
  J << dR_dbg_, Mat3::Zero(), dv_dbg_, dv_dba_, dp_dbg_, dp_dba_;
  J = lin.A * J + lin.B;
  dR_dbg_ = J.block<3, 3>(kTh, kInRate);
  dv_dbg_ = J.block<3, 3>(kV, kInRate);
  dv_dba_ = J.block<3, 3>(kV, kInForce);
  dp_dbg_ = J.block<3, 3>(kP, kInRate);
  dp_dba_ = J.block<3, 3>(kP, kInForce);

  // The midpoint reading of an interval averages two samples, but each sample is shared with the
  // neighbouring interval: summed over the window every sample still weighs dt, so the interval's
  // input noise is that of one sample, density^2 / dt (not half of it, which would make the
  // covariance twice too small against per-sample white noise).
  Eigen::Matrix<double, 6, 1> q;
  q << Vec3::Constant(noise_.gyro_noise_density * noise_.gyro_noise_density / dt),
      Vec3::Constant(noise_.accel_noise_density * noise_.accel_noise_density / dt);
  const Mat9 cov = lin.A * cov_ * lin.A.transpose() + lin.B * q.asDiagonal() * lin.B.transpose();
  cov_ = 0.5 * (cov + cov.transpose());

  dp_ += dv_ * dt + 0.5 * force_mid_in_bi * dt * dt;
  dv_ += force_mid_in_bi * dt;
  dR_ = R_bi_bk1;
  dt_s_ += dt;
}

bool ImuPreintegration::fromBuffer(const ImuBuffer& imu, double t0, double t1, const ImuNoise& noise,
                                   const Vec3& bg_lin, const Vec3& ba_lin, ImuPreintegration* out) {
  std::vector<ImuSample> samples;
  if (!imu.between(t0, t1, &samples)) return false;
  ImuPreintegration result(noise, bg_lin, ba_lin);
  for (const ImuSample& s : samples) {
    if (!result.addSample(s)) return false;
  }
  *out = std::move(result);
  return true;
}

Eigen::Matrix<double, 6, 6> ImuPreintegration::biasWalkCovariance() const {
  Eigen::Matrix<double, 6, 1> d;
  d << Vec3::Constant(noise_.gyro_random_walk * noise_.gyro_random_walk * dt_s_),
      Vec3::Constant(noise_.accel_random_walk * noise_.accel_random_walk * dt_s_);
  return d.asDiagonal();
}

Mat3 ImuPreintegration::correctedDR(const Vec3& bg) const {
  return dR_ * expSO3(dR_dbg_ * (bg - bg_lin_));
}

Vec3 ImuPreintegration::correctedDv(const Vec3& bg, const Vec3& ba) const {
  return dv_ + dv_dbg_ * (bg - bg_lin_) + dv_dba_ * (ba - ba_lin_);
}

Vec3 ImuPreintegration::correctedDp(const Vec3& bg, const Vec3& ba) const {
  return dp_ + dp_dbg_ * (bg - bg_lin_) + dp_dba_ * (ba - ba_lin_);
}

void ImuPreintegration::repropagate(const Vec3& bg_lin, const Vec3& ba_lin) {
  std::vector<ImuSample> samples;
  samples.swap(samples_);
  reset(bg_lin, ba_lin);
  samples_.reserve(samples.size());
  for (const ImuSample& s : samples) {
    if (!samples_.empty()) integrateInterval(samples_.back(), s);
    samples_.push_back(s);
  }
}

void ImuPreintegration::predict(const ImuState& s_i, const Vec3& gravity_in_w, ImuState* s_j) const {
  // The biases of s_i, not the linearization ones, are the model's: they enter through the
  // first-order corrections, and are carried to t_j unchanged (their walk is a separate term).
  const Mat3 R_w_bi = s_i.q_w_b.toRotationMatrix();
  const double T = dt_s_;
  ImuState out = s_i;
  out.t_s = s_i.t_s + T;
  out.q_w_b = (s_i.q_w_b * Quaternion::fromRotationMatrix(correctedDR(s_i.bg_rad_s))).normalized();
  out.v_b_in_w = s_i.v_b_in_w + gravity_in_w * T + R_w_bi * correctedDv(s_i.bg_rad_s, s_i.ba_m_s2);
  out.p_b_in_w = s_i.p_b_in_w + s_i.v_b_in_w * T + 0.5 * gravity_in_w * T * T +
                 R_w_bi * correctedDp(s_i.bg_rad_s, s_i.ba_m_s2);
  *s_j = out;
}

}  // namespace mono_msckf
