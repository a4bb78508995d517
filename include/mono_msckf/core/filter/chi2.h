// Chi-square quantiles for the Mahalanobis gate (Boost.Math, header-only).
#pragma once

#include <vector>

namespace mono_msckf {

// CDF of chi-square with k degrees of freedom (k >= 1, x >= 0).
double chi2Cdf(double x, int k);
// x such that chi2Cdf(x, k) = p, 0 < p < 1, k >= 1; NaN outside.
double chi2Quantile(double p, int k);

// Quantiles for dof 1..max_dof, computed once (the gate asks one per feature).
class Chi2Table {
 public:
  explicit Chi2Table(double p = 0.95, int max_dof = 500);
  // Beyond max_dof, computes on the fly.
  double operator()(int dof) const;
  double probability() const { return p_; }

 private:
  double p_;
  std::vector<double> q_;
};

}  // namespace mono_msckf
