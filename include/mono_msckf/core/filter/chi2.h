// Chi-square quantiles for the Mahalanobis gate, computed here (no Boost): Wilson-Hilferty
// start, then safeguarded Newton on the regularized lower incomplete gamma function.
#pragma once

#include <vector>

namespace mono_msckf {

// Regularized lower incomplete gamma P(a, x), a > 0, x >= 0 (series / continued fraction).
double regularizedGammaP(double a, double x);
// CDF of chi-square with k degrees of freedom.
double chi2Cdf(double x, int k);
// x such that chi2Cdf(x, k) = p, 0 < p < 1, k >= 1.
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
