// FilterState bookkeeping: removing a clone from anywhere in the window moves every remaining
// covariance block to its new place unchanged, and keeps the other clones in order.
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "mono_msckf/core/filter/state.h"

using namespace mono_msckf;

namespace {

// A state with n_clones clones (ids 100, 101, ...; distinct poses) and a random SPD covariance whose
// entries are all different, so a block moved to the wrong place cannot match by accident.
FilterState randomState(std::mt19937& rng, int n_clones, bool extrinsics) {
  std::normal_distribution<double> N(0.0, 1.0);
  FilterState s;
  s.estimate_extrinsics = extrinsics;
  for (int k = 0; k < n_clones; ++k) {
    Clone c;
    c.id = 100 + k;
    c.t_s = 1.0 + 0.05 * k;
    c.q_w_b = Quaternion::exp(Vec3(0.1 * k, -0.05 * k, 0.02));
    c.p_b_in_w = Vec3(k, 2.0 * k, -0.5 * k);
    s.clones.push_back(c);
  }
  const int n = s.dim();
  Eigen::MatrixXd A(n, n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) A(r, c) = N(rng);
  const Eigen::MatrixXd S = A * A.transpose() + n * Eigen::MatrixXd::Identity(n, n);
  s.P = 0.5 * (S + S.transpose());  // exactly symmetric
  return s;
}

}  // namespace

TEST(FilterState, RemovingAnyCloneShiftsEveryRemainingBlockExactly) {
  std::mt19937 rng(17);
  for (bool extrinsics : {true, false}) {
    for (int n_clones : {3, 5}) {
      for (int k = 0; k < n_clones; ++k) {
        SCOPED_TRACE(testing::Message() << "extrinsics " << extrinsics << ", " << n_clones << " clones, remove "
                                        << k);
        FilterState s = randomState(rng, n_clones, extrinsics);
        const FilterState before = s;
        ASSERT_TRUE(s.consistent());
        Eigen::LLT<Eigen::MatrixXd> llt(s.P);
        ASSERT_EQ(llt.info(), Eigen::Success);
        // Indices that stay: everything but the 6 of clone k, in their old order.
        std::vector<int> keep;
        for (int i = 0; i < before.dim(); ++i)
          if (i < before.cloneIndex(k) || i >= before.cloneIndex(k) + 6) keep.push_back(i);

        removeClone(k, &s);

        ASSERT_EQ(s.dim(), before.dim() - 6);
        ASSERT_TRUE(s.consistent());
        ASSERT_EQ(static_cast<int>(keep.size()), s.dim());
        int mismatches = 0;
        for (int r = 0; r < s.dim(); ++r)
          for (int c = 0; c < s.dim(); ++c) mismatches += s.P(r, c) != before.P(keep[r], keep[c]);
        EXPECT_EQ(mismatches, 0);
        // The clone list: clone k gone, the others in order with their poses.
        ASSERT_EQ(s.clones.size(), before.clones.size() - 1);
        for (int j = 0; j < static_cast<int>(s.clones.size()); ++j) {
          const Clone& was = before.clones[j < k ? j : j + 1];
          EXPECT_EQ(s.clones[j].id, was.id);
          EXPECT_EQ(s.clones[j].t_s, was.t_s);
          EXPECT_EQ(s.clones[j].p_b_in_w, was.p_b_in_w);
          EXPECT_EQ(s.clones[j].q_w_b.w(), was.q_w_b.w());
          EXPECT_EQ(s.clones[j].q_w_b.vec(), was.q_w_b.vec());
          EXPECT_EQ(s.findClone(was.id), j);
        }
        EXPECT_EQ(s.findClone(before.clones[k].id), -1);
        // IMU and extrinsic blocks untouched, covariance still symmetric.
        EXPECT_EQ(s.P.topLeftCorner(s.cloneStart(), s.cloneStart()),
                  before.P.topLeftCorner(before.cloneStart(), before.cloneStart()));
        EXPECT_EQ((s.P - s.P.transpose()).cwiseAbs().maxCoeff(), 0.0);
      }
    }
  }
}
