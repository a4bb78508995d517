#include "mono_msckf/core/filter/chi2.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/math/distributions/chi_squared.hpp>

namespace mono_msckf {

double chi2Cdf(double x, int k) {
  if (k < 1 || !(x >= 0.0)) return std::numeric_limits<double>::quiet_NaN();
  return boost::math::cdf(boost::math::chi_squared_distribution<double>(k), x);
}

double chi2Quantile(double p, int k) {
  if (!(p > 0.0 && p < 1.0) || k < 1) return std::numeric_limits<double>::quiet_NaN();
  return boost::math::quantile(boost::math::chi_squared_distribution<double>(k), p);
}

Chi2Table::Chi2Table(double p, int max_dof) : p_(p), q_(static_cast<std::size_t>(std::max(max_dof, 1)) + 1, 0.0) {
  for (std::size_t k = 1; k < q_.size(); ++k) q_[k] = chi2Quantile(p, static_cast<int>(k));
}

double Chi2Table::operator()(int dof) const {
  if (dof < 1) return 0.0;
  if (static_cast<std::size_t>(dof) < q_.size()) return q_[static_cast<std::size_t>(dof)];
  return chi2Quantile(p_, dof);
}

}  // namespace mono_msckf
