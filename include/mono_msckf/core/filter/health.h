// Divergence checks run after every update: the caller (Estimator) reports kDiverged with the
// message and the application decides to reset().
#pragma once

#include <string>

#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/state.h"

namespace mono_msckf {

// kOk, or kDiverged with *message naming what failed: non-finite state or covariance, covariance
// not positive semidefinite (pivoted LDLT), speed or a bias beyond its limit.
// full_psd_check: also run the O(n^3) positive-semidefiniteness test.
Health checkHealth(const FilterState& s, const EstimatorOptions& opt, std::string* message, bool full_psd_check = true);

}  // namespace mono_msckf
