#include "mono_msckf/core/init/dense_lm.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace mono_msckf {
namespace init {

Eigen::MatrixXd schurReduce(const Eigen::MatrixXd& H, int m) {
  const int np = static_cast<int>(H.rows()) - m;
  const Eigen::VectorXd Dinv = H.diagonal().tail(m).cwiseInverse();
  const Eigen::MatrixXd Hpl = H.topRightCorner(np, m);
  return H.topLeftCorner(np, np) - Hpl * Dinv.asDiagonal() * Hpl.transpose();
}

bool schurSolve(const Eigen::MatrixXd& H, const Eigen::VectorXd& rhs, int m, Eigen::VectorXd* dx) {
  const int n = static_cast<int>(H.rows()), np = n - m;
  if (m <= 0) {
    Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
    *dx = ldlt.solve(rhs);
    return ldlt.info() == Eigen::Success && dx->allFinite();
  }
  const Eigen::VectorXd Dinv = H.diagonal().tail(m).cwiseInverse();
  const Eigen::MatrixXd Hpl = H.topRightCorner(np, m);
  const Eigen::MatrixXd S = H.topLeftCorner(np, np) - Hpl * Dinv.asDiagonal() * Hpl.transpose();
  const Eigen::VectorXd rs = rhs.head(np) - Hpl * Dinv.cwiseProduct(rhs.tail(m));
  Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  dx->resize(n);
  dx->head(np) = ldlt.solve(rs);
  dx->tail(m) = Dinv.cwiseProduct(rhs.tail(m) - Hpl.transpose() * dx->head(np));
  return ldlt.info() == Eigen::Success && dx->allFinite();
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
    Eigen::MatrixXd A = H;
    A.diagonal() += lambda * (H.diagonal().array() + 1e-9).matrix();
    Eigen::VectorXd dx;
    if (!schurSolve(A, -g, problem->diagonalTail(), &dx)) {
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
