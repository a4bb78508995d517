// IMU pre-integration between two frames i and j (Yang & Shen report, section 4.2), used by the
// dynamic initializer: the relative motion of the body over [t_i, t_j] from the IMU alone, in the
// body frame b_i at t_i, independent of the (unknown) state at t_i:
//   dR = R_bi_bj                      (rotates b_j vectors into b_i)
//   dv = R_w_bi^T (v_j - v_i - g dt)  (m/s, gravity removed)
//   dp = R_w_bi^T (p_j - p_i - v_i dt - g dt^2 / 2)
// for the linearization biases bg_lin, ba_lin; other biases are applied to first order through the
// bias Jacobians (correctedDR/Dv/Dp) until repropagate() re-integrates from the raw samples.
// Error state of the pre-integrated measurement, ordered as the filter's: [dtheta, dv, dp, dbg, dba],
// dtheta a RIGHT perturbation: true dR = dR * Exp(dtheta) (the report's convention; the filter's
// world-frame error lives in imu_types.h and is not used here).
// Integration: midpoint (mean of consecutive samples) over each interval; noise from the
// continuous densities of ImuNoise (discrete std = density / sqrt(dt)), taken as white over time:
// the measurement covariance grows as density^2 per second whatever the sample spacing.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/imu/imu_buffer.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

using Mat9 = Eigen::Matrix<double, 9, 9>;

class ImuPreintegration {
 public:
  ImuPreintegration(const ImuNoise& noise, const Vec3& bg_lin, const Vec3& ba_lin);

  // Adds the interval from the previous sample to s (the first sample only sets the start).
  // Samples must have increasing time; false (nothing changed) otherwise or if non-finite.
  bool addSample(const ImuSample& s);
  // Pre-integrates [t0, t1] of a buffer (interpolated end samples); false if not covered.
  static bool fromBuffer(const ImuBuffer& imu, double t0, double t1, const ImuNoise& noise,
                         const Vec3& bg_lin, const Vec3& ba_lin, ImuPreintegration* out);

  double dt() const { return dt_s_; }
  const Mat3& dR() const { return dR_; }
  const Vec3& dv() const { return dv_; }
  const Vec3& dp() const { return dp_; }
  const Vec3& bgLin() const { return bg_lin_; }
  const Vec3& baLin() const { return ba_lin_; }
  // d(dtheta)/d(bg) etc.: Jacobians of the measurement w.r.t. the linearization biases.
  const Mat3& dR_dbg() const { return dR_dbg_; }
  const Mat3& dv_dbg() const { return dv_dbg_; }
  const Mat3& dv_dba() const { return dv_dba_; }
  const Mat3& dp_dbg() const { return dp_dbg_; }
  const Mat3& dp_dba() const { return dp_dba_; }
  // Covariance of [dtheta, dv, dp] from the measurement noise (the bias random walk between the
  // frames is in biasWalkCovariance()).
  const Mat9& covariance() const { return cov_; }
  // Covariance of the bias change over dt: diag(n_wg^2 dt I, n_wa^2 dt I).
  Eigen::Matrix<double, 6, 6> biasWalkCovariance() const;

  // First-order correction to other biases (no re-integration).
  Mat3 correctedDR(const Vec3& bg) const;
  Vec3 correctedDv(const Vec3& bg, const Vec3& ba) const;
  Vec3 correctedDp(const Vec3& bg, const Vec3& ba) const;
  // Re-integrates the stored samples with new linearization biases (for a large bias change).
  void repropagate(const Vec3& bg_lin, const Vec3& ba_lin);

  // Prediction of the state at t_j from the state at t_i and gravity (the residual's model). The
  // biases of s_i enter through the first-order corrections and are carried to s_j unchanged.
  void predict(const ImuState& s_i, const Vec3& gravity_in_w, ImuState* s_j) const;

 private:
  void reset(const Vec3& bg_lin, const Vec3& ba_lin);
  void integrateInterval(const ImuSample& a, const ImuSample& b);

  ImuNoise noise_;
  Vec3 bg_lin_, ba_lin_;
  std::vector<ImuSample> samples_;
  double dt_s_ = 0.0;
  Mat3 dR_ = Mat3::Identity();
  Vec3 dv_ = Vec3::Zero(), dp_ = Vec3::Zero();
  Mat3 dR_dbg_ = Mat3::Zero(), dv_dbg_ = Mat3::Zero(), dv_dba_ = Mat3::Zero(), dp_dbg_ = Mat3::Zero(),
       dp_dba_ = Mat3::Zero();
  Mat9 cov_ = Mat9::Zero();
};

}  // namespace mono_msckf
