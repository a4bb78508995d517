// A small dense Levenberg-Marquardt loop for the initializer's problems (SfM bundle adjustment,
// the visual-inertial window): a few hundred unknowns, so a dense Cholesky of the normal equations
// is cheaper to write and to trust than a sparse solver, and fast enough (the window is solved once).
// The problem owns its state, its manifold update and the construction of H and g; this file owns
// only the damping strategy.
#pragma once

#include <Eigen/Core>

namespace mono_msckf {
namespace init {

class LmProblem {
 public:
  virtual ~LmProblem() = default;
  virtual int dim() const = 0;
  // Gauss-Newton normal equations at the current state: H = J^T J, g = J^T r (whitened, robust
  // weights applied), returns the cost 0.5 * sum of (robustified) squared residuals.
  virtual double linearize(Eigen::MatrixXd* H, Eigen::VectorXd* g) = 0;
  virtual double cost() const = 0;
  // Applies the step dx (manifold plus) after saving the state, so a rejected step can be undone.
  virtual void saveState() = 0;
  virtual void restoreState() = 0;
  virtual void plus(const Eigen::VectorXd& dx) = 0;
  // Number of trailing unknowns whose block of H is diagonal (inverse depths: one landmark does
  // not couple with another). They are eliminated by a Schur complement, so the dense solve is
  // only over the poses.
  virtual int diagonalTail() const { return 0; }
};

// Schur complement of H on its diagonal tail of size m: S = H_pp - H_pl D^-1 H_lp.
Eigen::MatrixXd schurReduce(const Eigen::MatrixXd& H, int m);
// Solves (H + diag(extra_diagonal)) dx = rhs through the Schur complement of its diagonal tail;
// false if singular.
bool schurSolve(const Eigen::MatrixXd& H, const Eigen::VectorXd& extra_diagonal, const Eigen::VectorXd& rhs, int m,
                Eigen::VectorXd* dx);

struct LmOptions {
  int max_iterations = 20;
  double initial_lambda = 1e-4;      // H.diagonal() multiplier (Marquardt)
  double rel_cost_tolerance = 1e-6;  // stop when an accepted step gains less than this fraction
  double step_tolerance = 1e-9;      // stop when |dx| is below this
};

struct LmSummary {
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  bool converged = false;
};

LmSummary solveLm(LmProblem* problem, const LmOptions& opt);

// Adds one residual block's J^T J and J^T r to dense normal equations: J is split in column
// groups, cols[k] is the first column of group k in the global vector (negative: held constant,
// skipped), widths[k] its width. The blocks are a few columns wide: coefficient-wise (lazy)
// products, which skip the general matrix-product set-up that dominates at these sizes.
template <int N, typename JType, typename RType>
void accumulateNormal(const Eigen::MatrixBase<JType>& J, const Eigen::MatrixBase<RType>& r, const int (&cols)[N],
                      const int (&widths)[N], Eigen::MatrixXd* H, Eigen::VectorXd* g) {
  int ja = 0;
  for (int a = 0; a < N; ++a) {
    if (cols[a] >= 0) {
      const auto Ja = J.middleCols(ja, widths[a]);
      g->segment(cols[a], widths[a]).noalias() += Ja.transpose().lazyProduct(r);
      int jb = 0;
      for (int b = 0; b < N; ++b) {
        if (cols[b] >= 0)
          H->block(cols[a], cols[b], widths[a], widths[b]).noalias() +=
              Ja.transpose().lazyProduct(J.middleCols(jb, widths[b]));
        jb += widths[b];
      }
    }
    ja += widths[a];
  }
}

}  // namespace init
}  // namespace mono_msckf
