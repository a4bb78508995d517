#include "mono_msckf/core/filter/chi2.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mono_msckf {

namespace {
constexpr double kEps = 1e-15;
constexpr int kMaxIter = 500;

// Series: P(a,x) = e^-x x^a / Gamma(a+1) * sum_n x^n / ((a+1)...(a+n)).
double gammaSeries(double a, double x) {
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < kMaxIter; ++n) {
    term *= x / (a + n);
    sum += term;
    if (std::fabs(term) < std::fabs(sum) * kEps) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

// Continued fraction for Q(a,x) = 1 - P(a,x) (modified Lentz), valid for x > a + 1.
double gammaContinuedFraction(double a, double x) {
  const double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < kMaxIter; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < kEps) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}
}  // namespace

double regularizedGammaP(double a, double x) {
  if (x <= 0.0) return 0.0;
  if (x < a + 1.0) return gammaSeries(a, x);
  return 1.0 - gammaContinuedFraction(a, x);
}

double chi2Cdf(double x, int k) { return regularizedGammaP(0.5 * k, 0.5 * x); }

double chi2Quantile(double p, int k) {
  if (!(p > 0.0 && p < 1.0) || k < 1) return std::numeric_limits<double>::quiet_NaN();
  // Normal quantile by bisection on erfc (only needed for the starting point).
  double lo = -10.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  const double z = 0.5 * (lo + hi);
  const double h = 2.0 / (9.0 * k);
  double x = std::max(1e-8, k * std::pow(1.0 - h + z * std::sqrt(h), 3));  // Wilson-Hilferty
  // Safeguarded Newton: keep a bracket [xl, xh] around the root.
  double xl = 0.0, xh = std::max(2.0 * x, 10.0 * k + 100.0);
  const double a = 0.5 * k;
  for (int i = 0; i < 100; ++i) {
    const double f = chi2Cdf(x, k) - p;
    if (std::fabs(f) < 1e-14) break;
    (f < 0.0 ? xl : xh) = x;
    const double pdf = std::exp((a - 1.0) * std::log(x) - 0.5 * x - a * std::log(2.0) - std::lgamma(a));
    double xn = x - f / pdf;
    if (!(xn > xl && xn < xh)) xn = 0.5 * (xl + xh);
    if (std::fabs(xn - x) < 1e-13 * x) {
      x = xn;
      break;
    }
    x = xn;
  }
  return x;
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
