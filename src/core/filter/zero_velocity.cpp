#include "mono_msckf/core/filter/zero_velocity.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "mono_msckf/core/filter/update.h"

namespace mono_msckf {

const OptionList<ZeroVelocityOptions>& zeroVelocityOptionList() {
  using O = ZeroVelocityOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("enabled", &O::enabled, checks::any<bool>(), "", "apply v = 0 on still frames (no feature has parallax)")
        .add("max_displacement_px", &O::max_displacement_px, checks::positive<double>(), "px",
             "largest tracked-feature motion between frames to call a frame still")
        .add("min_tracked_features", &O::min_tracked_features, checks::atLeast(1), "count",
             "fewer tracked features: the image cannot tell")
        .add("velocity_std_m_s", &O::velocity_std_m_s, checks::positive<double>(), "m/s",
             "noise of the v = 0 measurement (vibration, KLT noise)")
        .add("chi2_multiplier", &O::chi2_multiplier, checks::positive<double>(), "",
             "gate: refused when v' S^-1 v > this x chi2_0.95(3)")
        .add("persist_frames", &O::persist_frames, checks::atLeast(1), "frames",
             "still frames refused in a row, then applied with its noise raised to pass the gate");
    return l;
  }();
  return list;
}

const char* toString(ZuptResult r) {
  switch (r) {
    case ZuptResult::kNotStill: return "not still";
    case ZuptResult::kApplied: return "zero-velocity update applied";
    case ZuptResult::kRejectedByGate: return "zero-velocity update refused by the chi-square gate";
    case ZuptResult::kFailed: return "zero-velocity update failed (innovation covariance not PD)";
    case ZuptResult::kAppliedSoftened: return "zero-velocity update applied with its noise raised to pass the gate";
  }
  return "unknown";
}

bool frameLooksStill(const FeatureFrame& f, const ZeroVelocityOptions& o) {
  return o.enabled && f.num_tracked >= o.min_tracked_features && f.max_displacement_px >= 0.0 &&
         f.max_displacement_px <= o.max_displacement_px;
}

ZuptResult zeroVelocityUpdate(const ZeroVelocityOptions& o, const Chi2Table& chi2, FilterState* s, bool soften) {
  double sigma2 = o.velocity_std_m_s * o.velocity_std_m_s;
  const Vec3 r = -s->imu.v_b_in_w;  // measurement 0 minus prediction
  const Mat3 P_vv = s->P.block<3, 3>(kErrVel, kErrVel);
  const double threshold = o.chi2_multiplier * chi2(3);
  const double gamma = r.dot((P_vv + sigma2 * Mat3::Identity()).ldlt().solve(r));
  bool softened = false;
  if (!(gamma < threshold)) {
    if (!soften || !std::isfinite(gamma)) return ZuptResult::kRejectedByGate;
    // With noise sigma2' >= |r|^2 / threshold, r' (P_vv + sigma2' I)^-1 r <= |r|^2 / sigma2' <= threshold.
    sigma2 = std::max(sigma2, r.squaredNorm() / threshold);
    softened = true;
  }
  Eigen::VectorXd dx;
  if (!kalmanCorrection(Eigen::MatrixXd::Identity(3, 3), r, kErrVel, sigma2, &s->P, &dx)) return ZuptResult::kFailed;
  injectErrorState(dx, s);
  return softened ? ZuptResult::kAppliedSoftened : ZuptResult::kApplied;
}

}  // namespace mono_msckf
