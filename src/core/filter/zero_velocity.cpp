#include "mono_msckf/core/filter/zero_velocity.h"

#include <Eigen/Cholesky>

#include "mono_msckf/core/filter/update.h"

namespace mono_msckf {

const char* toString(ZuptResult r) {
  switch (r) {
    case ZuptResult::kNotStill: return "not still";
    case ZuptResult::kApplied: return "zero-velocity update applied";
    case ZuptResult::kRejectedByGate: return "zero-velocity update refused by the chi-square gate";
    case ZuptResult::kFailed: return "zero-velocity update failed (innovation covariance not PD)";
  }
  return "unknown";
}

bool frameLooksStill(const FeatureFrame& f, const ZeroVelocityOptions& o) {
  return o.enabled && f.num_tracked >= o.min_tracked_features && f.max_displacement_px >= 0.0 &&
         f.max_displacement_px <= o.max_displacement_px;
}

ZuptResult zeroVelocityUpdate(const ZeroVelocityOptions& o, const Chi2Table& chi2, FilterState* s) {
  const double sigma2 = o.velocity_std_m_s * o.velocity_std_m_s;
  const Vec3 r = -s->imu.v_b_in_w;  // measurement 0 minus prediction
  const Mat3 S = s->P.block<3, 3>(kErrVel, kErrVel) + sigma2 * Mat3::Identity();
  const double gamma = r.dot(S.ldlt().solve(r));
  if (!(gamma < o.chi2_multiplier * chi2(3))) return ZuptResult::kRejectedByGate;
  Eigen::VectorXd dx;
  if (!kalmanCorrection(Eigen::MatrixXd::Identity(3, 3), r, kErrVel, sigma2, &s->P, &dx)) return ZuptResult::kFailed;
  injectErrorState(dx, s);
  return ZuptResult::kApplied;
}

}  // namespace mono_msckf
