#include "mono_msckf/core/init/dense_lm.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/Cholesky>

namespace mono_msckf {
namespace init {

namespace {

// S = H_pp - H_pl D^-1 H_lp, with H_pl visited column by column: a landmark couples only with the
// poses that observe it, so each column has few non-zero rows and its outer product touches only
// those. A dense product would cost np^2 m; this costs the sum over landmarks of (rows seen)^2.
Eigen::MatrixXd schurComplement(const Eigen::MatrixXd& H, const Eigen::VectorXd& extra_diagonal, int m,
                                 const Eigen::VectorXd& Dinv) {
  const int np = static_cast<int>(H.rows()) - m;
  Eigen::MatrixXd S = H.topLeftCorner(np, np);
  S.diagonal() += extra_diagonal.head(np);
  std::vector<int> rows;
  std::vector<double> vals;
  rows.reserve(np);
  vals.reserve(np);
  for (int j = 0; j < m; ++j) {
    const double* col = H.data() + static_cast<std::ptrdiff_t>(np + j) * H.rows();
    rows.clear();
    vals.clear();
    for (int r = 0; r < np; ++r)
      if (col[r] != 0.0) {
        rows.push_back(r);
        vals.push_back(col[r]);
      }
    const double d = Dinv(j);
    const int k = static_cast<int>(rows.size());
    for (int b = 0; b < k; ++b) {
      const double vb = vals[b] * d;
      double* S_col = S.data() + static_cast<std::ptrdiff_t>(rows[b]) * np;
      for (int a = 0; a < k; ++a) S_col[rows[a]] -= vals[a] * vb;
    }
  }
  return S;
}

}  // namespace

Eigen::MatrixXd schurReduce(const Eigen::MatrixXd& H, int m) {
  return schurComplement(H, Eigen::VectorXd::Zero(H.rows()), m, H.diagonal().tail(m).cwiseInverse());
}

bool schurSolve(const Eigen::MatrixXd& H, const Eigen::VectorXd& extra_diagonal, const Eigen::VectorXd& rhs, int m,
                Eigen::VectorXd* dx) {
  const int n = static_cast<int>(H.rows()), np = n - m;
  if (m <= 0) {
    Eigen::MatrixXd A = H;
    A.diagonal() += extra_diagonal;
    Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
    *dx = ldlt.solve(rhs);
    return ldlt.info() == Eigen::Success && dx->allFinite();
  }
  const Eigen::VectorXd Dinv = (H.diagonal().tail(m) + extra_diagonal.tail(m)).cwiseInverse();
  const Eigen::MatrixXd S = schurComplement(H, extra_diagonal, m, Dinv);
  const auto Hpl = H.topRightCorner(np, m);
  const Eigen::VectorXd rs = rhs.head(np) - Hpl * Dinv.cwiseProduct(rhs.tail(m));
  // S is positive definite whenever the (damped) H is: the blocked Cholesky is the fast path, the
  // pivoting LDLT the fallback for a nearly singular S.
  dx->resize(n);
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() == Eigen::Success) {
    dx->head(np) = llt.solve(rs);
  } else {
    Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
    if (ldlt.info() != Eigen::Success) return false;
    dx->head(np) = ldlt.solve(rs);
  }
  dx->tail(m) = Dinv.cwiseProduct(rhs.tail(m) - Hpl.transpose() * dx->head(np));
  return dx->allFinite();
}

LmSummary solveLm(LmProblem* problem, const LmOptions& opt) {
  LmSummary s;
  const int n = problem->dim();
  Eigen::MatrixXd H(n, n);
  Eigen::VectorXd g(n);
  H.setZero();
  g.setZero();
  double cost = problem->linearize(&H, &g);
  s.initial_cost = cost;
  // Marquardt damping: lambda scales H's own diagonal, so it is dimensionless.
  double lambda = opt.initial_lambda;
  double nu = 2.0;
  for (int it = 0; it < opt.max_iterations; ++it) {
    s.iterations = it + 1;
    // The damped matrix is H plus a diagonal: passed apart, H (mostly the landmark block) is not copied.
    const Eigen::VectorXd damping = lambda * (H.diagonal().array() + 1e-9).matrix();
    Eigen::VectorXd dx;
    if (!schurSolve(H, damping, -g, problem->diagonalTail(), &dx)) {
      lambda *= nu;
      nu *= 2.0;
      continue;
    }
    if (dx.norm() < opt.step_tolerance) {
      s.converged = true;
      break;
    }
    problem->saveState();
    problem->plus(dx);
    const double new_cost = problem->cost();
    // Gain ratio: actual over the decrease predicted by the damped quadratic model.
    const double predicted = -(dx.dot(g) + 0.5 * dx.dot(H * dx));
    const double rho = (cost - new_cost) / std::max(predicted, 1e-300);
    if (std::isfinite(new_cost) && new_cost < cost && rho > 0.0) {
      const double gain = (cost - new_cost) / std::max(cost, 1e-300);
      lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
      nu = 2.0;
      H.setZero();
      g.setZero();
      cost = problem->linearize(&H, &g);
      if (gain < opt.rel_cost_tolerance) {
        s.converged = true;
        break;
      }
    } else {
      problem->restoreState();
      lambda *= nu;
      nu *= 2.0;
    }
  }
  s.final_cost = cost;
  return s;
}

}  // namespace init
}  // namespace mono_msckf
