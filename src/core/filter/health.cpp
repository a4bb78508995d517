#include "mono_msckf/core/filter/health.h"

#include <sstream>

#include <Eigen/Cholesky>

namespace mono_msckf {

namespace {
// Right after augmentation a clone equals the IMU pose, so P is legitimately singular (PSD, not
// PD): a pivoted LDLT with a relative tolerance on its diagonal separates that from a genuinely
// indefinite covariance.
bool positiveSemidefinite(const Eigen::MatrixXd& P) {
  Eigen::LDLT<Eigen::MatrixXd> ldlt(P);
  // (info() is not used: Eigen flags a rounding-level negative pivot of a PSD matrix as an issue.)
  const Eigen::VectorXd D = ldlt.vectorD();
  return D.allFinite() && D.minCoeff() >= -1e-9 * std::max(D.maxCoeff(), 1e-300);
}
}  // namespace

Health checkHealth(const FilterState& s, const EstimatorOptions& opt, std::string* message, bool full_psd_check) {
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
