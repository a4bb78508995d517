// The initializer's Levenberg-Marquardt pieces: the Schur complement on the landmark (diagonal)
// tail against a dense factorization of the same system, with and without the damping diagonal,
// and the normal-equation accumulation against J^T J built whole.
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "mono_msckf/core/init/dense_lm.h"

using namespace mono_msckf::init;

namespace {

// Normal equations shaped like the window's: np pose unknowns, m landmarks that each see a few
// random 3-wide pose blocks (so most of H_pl is zero), plus a prior that makes H definite.
Eigen::MatrixXd bundleLikeNormalEquations(int pose_blocks, int m, std::mt19937* rng) {
  const int np = 3 * pose_blocks, n = np + m;
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<int> block(0, pose_blocks - 1);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (int j = 0; j < m; ++j) {
    for (int obs = 0; obs < 4; ++obs) {
      Eigen::Matrix<double, 2, 7> J;  // pose block (6: two 3-wide groups) and the landmark
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 7; ++c) J(r, c) = g(*rng);
      const Eigen::Vector2d res(g(*rng), g(*rng));
      const int a = block(*rng), b = block(*rng);
      if (a == b) continue;
      const int cols[3] = {3 * a, 3 * b, np + j};
      const int widths[3] = {3, 3, 1};
      Eigen::VectorXd unused = Eigen::VectorXd::Zero(n);
      accumulateNormal<3>(J, res, cols, widths, &H, &unused);
    }
    H(np + j, np + j) += 0.1;  // every landmark has curvature even if all its draws collided
  }
  H.topLeftCorner(np, np).diagonal().array() += 0.5;
  return H;
}

}  // namespace

TEST(DenseLm, SchurSolveMatchesDenseSolveWithAndWithoutDamping) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const int pose_blocks = 12, m = 80, n = 3 * pose_blocks + m;
    const Eigen::MatrixXd H = bundleLikeNormalEquations(pose_blocks, m, &rng);
    const Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
    for (double lambda : {0.0, 1e-3, 10.0}) {
      const Eigen::VectorXd damping = lambda * H.diagonal();
      Eigen::MatrixXd A = H;
      A.diagonal() += damping;
      const Eigen::VectorXd dense = A.ldlt().solve(rhs);
      Eigen::VectorXd dx;
      ASSERT_TRUE(schurSolve(H, damping, rhs, m, &dx));
      EXPECT_LT((dx - dense).norm(), 1e-9 * dense.norm()) << "trial " << trial << " lambda " << lambda;
      // The landmark-free path (m = 0) is the plain dense solve.
      Eigen::VectorXd dx0;
      ASSERT_TRUE(schurSolve(H, damping, rhs, 0, &dx0));
      EXPECT_LT((dx0 - dense).norm(), 1e-9 * dense.norm());
    }
  }
}

TEST(DenseLm, SchurReduceIsTheDenseComplement) {
  std::mt19937 rng(11);
  const int pose_blocks = 10, m = 60, np = 3 * pose_blocks;
  const Eigen::MatrixXd H = bundleLikeNormalEquations(pose_blocks, m, &rng);
  const Eigen::MatrixXd Hpl = H.topRightCorner(np, m);
  const Eigen::MatrixXd expected =
      H.topLeftCorner(np, np) - Hpl * H.diagonal().tail(m).cwiseInverse().asDiagonal() * Hpl.transpose();
  const Eigen::MatrixXd S = schurReduce(H, m);
  EXPECT_LT((S - expected).norm(), 1e-10 * expected.norm());
  // Its inverse is the pose block of H's inverse (the marginal the initializer hands over).
  const Eigen::MatrixXd P_dense = H.inverse().topLeftCorner(np, np);
  EXPECT_LT((S.inverse() - P_dense).norm(), 1e-8 * P_dense.norm());
}

TEST(DenseLm, AccumulatedNormalEquationsAreJtJ) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 20;
  Eigen::MatrixXd J_full = Eigen::MatrixXd::Zero(0, n);
  Eigen::VectorXd r_full(0);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd grad = Eigen::VectorXd::Zero(n);
  for (int k = 0; k < 30; ++k) {
    Eigen::Matrix<double, 2, 5> J;
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 5; ++c) J(r, c) = g(rng);
    const Eigen::Vector2d res(g(rng), g(rng));
    // Group 0: 3 columns at (k % 5) * 3; group 1: held constant (skipped); group 2: 1 column.
    const int cols[3] = {(k % 5) * 3, -1, 15 + k % 5};
    const int widths[3] = {3, 1, 1};
    accumulateNormal<3>(J, res, cols, widths, &H, &grad);
    Eigen::MatrixXd row = Eigen::MatrixXd::Zero(2, n);
    row.middleCols(cols[0], 3) = J.leftCols<3>();
    row.col(cols[2]) = J.col(4);
    J_full.conservativeResize(J_full.rows() + 2, n);
    J_full.bottomRows(2) = row;
    r_full.conservativeResize(r_full.size() + 2);
    r_full.tail(2) = res;
  }
  EXPECT_LT((H - J_full.transpose() * J_full).norm(), 1e-12 * H.norm());
  EXPECT_LT((grad - J_full.transpose() * r_full).norm(), 1e-12 * grad.norm());
}
