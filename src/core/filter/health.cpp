#include "mono_msckf/core/filter/health.h"

#include <algorithm>
#include <sstream>

#include <Eigen/Cholesky>

namespace mono_msckf {

namespace {
// Smallest LDLT pivot of P (pivoted; info() is not used: Eigen flags a rounding-level negative
// pivot of a PSD matrix as an issue).
double minPivot(const Eigen::MatrixXd& P, double* max_pivot) {
  Eigen::LDLT<Eigen::MatrixXd> ldlt(P);
  const Eigen::VectorXd D = ldlt.vectorD();
  if (!D.allFinite()) return -1.0;
  if (max_pivot) *max_pivot = D.maxCoeff();
  return D.minCoeff();
}

// Right after augmentation a clone equals the IMU pose, so P is legitimately singular (PSD, not
// PD), and rounding leaves slightly negative pivots. Their size depends on how P is scaled: relative
// to the largest pivot when large variances dominate (a propagation without updates: position
// variances of 1e4 m^2 beside 1e-5 rad^2), relative to each variance when the state mixes scales
// (a converged t_d of 1e-9 s^2: measured -1.4e-8 of the largest pivot on a rendered run). Only a
// covariance indefinite by both measures is flagged (a genuine loss is far beyond both).
bool positiveSemidefinite(const Eigen::MatrixXd& P) {
  double max_pivot = 0.0;
  const double raw = minPivot(P, &max_pivot);
  if (raw >= -1e-9 * std::max(max_pivot, 1e-300)) return true;
  // On the correlation matrix D^-1/2 P D^-1/2 (unit diagonal): measured down to -1.3e-9 on the
  // same rendered run.
  const Eigen::VectorXd inv_std = P.diagonal().cwiseSqrt().cwiseInverse();
  if (!inv_std.allFinite()) return false;
  return minPivot(inv_std.asDiagonal() * P * inv_std.asDiagonal(), nullptr) >= -1e-6;
}
}  // namespace

const OptionList<HealthLimits>& healthLimitsOptionList() {
  using O = HealthLimits;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("max_speed_m_s", &O::max_speed_m_s, checks::positive<double>(), "m/s", "speed beyond this: diverged")
        .add("max_gyro_bias_rad_s", &O::max_gyro_bias_rad_s, checks::positive<double>(), "rad/s",
             "gyro bias beyond this: diverged")
        .add("max_accel_bias_m_s2", &O::max_accel_bias_m_s2, checks::positive<double>(), "m/s^2",
             "accelerometer bias beyond this: diverged");
    return l;
  }();
  return list;
}

Health checkHealth(const FilterState& s, const HealthLimits& opt, std::string* message, bool full_psd_check) {
  std::ostringstream os;
  bool finite = s.imu.allFinite() && s.extrinsics.q_b_c.allFinite() && s.extrinsics.p_c_in_b.allFinite();
  for (const Clone& c : s.clones) finite = finite && c.q_w_b.allFinite() && c.p_b_in_w.allFinite();
  if (!finite) {
    os << "non-finite nominal state";
  } else if (!s.consistent()) {
    os << "covariance size " << s.P.rows() << "x" << s.P.cols() << " does not match state dim " << s.dim();
  } else if (!s.P.allFinite()) {
    os << "non-finite covariance";
  } else if ((s.P.diagonal().array() <= 0.0).any()) {
    os << "covariance has a non-positive diagonal entry";
  } else if (full_psd_check && !positiveSemidefinite(s.P)) {
    os << "covariance not positive (semi)definite";
  } else if (s.imu.v_b_in_w.norm() > opt.max_speed_m_s) {
    os << "speed " << s.imu.v_b_in_w.norm() << " m/s beyond max_speed_m_s " << opt.max_speed_m_s;
  } else if (s.imu.bg_rad_s.cwiseAbs().maxCoeff() > opt.max_gyro_bias_rad_s) {
    os << "gyro bias " << s.imu.bg_rad_s.transpose() << " rad/s beyond max_gyro_bias_rad_s " << opt.max_gyro_bias_rad_s;
  } else if (s.imu.ba_m_s2.cwiseAbs().maxCoeff() > opt.max_accel_bias_m_s2) {
    os << "accel bias " << s.imu.ba_m_s2.transpose() << " m/s^2 beyond max_accel_bias_m_s2 " << opt.max_accel_bias_m_s2;
  } else {
    if (message) message->clear();
    return Health::kOk;
  }
  if (message) *message = os.str();
  return Health::kDiverged;
}

}  // namespace mono_msckf
