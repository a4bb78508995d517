// Divergence checks run after every update: the caller (Estimator) reports kDiverged with the
// message and the application decides to reset().
#pragma once

#include <string>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/filter/state.h"
#include "mono_msckf/core/types/health.h"

namespace mono_msckf {

// Beyond any of these the state is taken as diverged.
struct HealthLimits {
  double max_speed_m_s = 30.0;
  double max_gyro_bias_rad_s = 0.5;
  double max_accel_bias_m_s2 = 3.0;
};
// Keys (under estimator/) and checks (config/option_list.h).
const OptionList<HealthLimits>& healthLimitsOptionList();

// kOk, or kDiverged with *message naming what failed: non-finite state or covariance, covariance
// not positive semidefinite (pivoted LDLT), speed or a bias beyond its limit.
// full_psd_check: also run the O(n^3) positive-semidefiniteness test.
Health checkHealth(const FilterState& s, const HealthLimits& limits, std::string* message, bool full_psd_check = true);

}  // namespace mono_msckf
