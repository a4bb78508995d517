// Per-frame accumulated transition equals step-by-step covariance propagation; clone Jacobian.
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "mono_msckf/core/filter/augment.h"
#include "support/feature_sim.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {
FilterState randomState(std::mt19937& rng, int clones) {
  FilterState s;
  s.estimate_extrinsics = true;
  for (int k = 0; k < clones; ++k) {
    Clone c;
    c.id = k;
    s.clones.push_back(c);
  }
  const int n = s.dim();
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n) * 0.1;
  s.P = A * A.transpose() + Eigen::MatrixXd::Identity(n, n) * 1e-4;
  return s;
}
}  // namespace

TEST(FilterPropagation, AccumulatedEqualsStepByStep) {
  std::mt19937 rng(1);
  FeatureSimOptions so;
  so.duration_s = 2.0;
  const SimData d = simulate(so);
  PropagatorOptions po;
  po.noise = so.noise;
  const ImuPropagator prop(po);
  ImuBuffer buf;
  for (const auto& s : d.imu) buf.push(s);

  FilterState a = randomState(rng, 5);
  a.imu = d.imu_truth[3];
  a.imu.t_s = d.imu[3].t_s + 0.0021;  // between samples
  FilterState b = a;
  const double t1 = a.imu.t_s + 0.0537;
  ASSERT_TRUE(propagateTo(prop, buf, t1, &a, nullptr));
  // Step by step.
  std::vector<ImuSample> s;
  ASSERT_TRUE(buf.between(b.imu.t_s, t1, &s));
  for (std::size_t k = 0; k + 1 < s.size(); ++k) {
    Mat15 Phi, Q;
    ASSERT_TRUE(propagated(prop.propagate(s[k], s[k + 1], &b.imu, &Phi, &Q)));
    propagateCovariance(Phi, Q, &b.P);
  }
  const double rel = (a.P - b.P).norm() / b.P.norm();
  std::printf("[propagation] %zu IMU steps: accumulated vs step-by-step covariance, relative difference %.2e\n",
              s.size() - 1, rel);
  EXPECT_LT(rel, 1e-12);
  EXPECT_NEAR(a.imu.t_s, t1, 1e-12);
  EXPECT_LT((a.imu.p_b_in_w - b.imu.p_b_in_w).norm(), 1e-12);
}

TEST(FilterPropagation, RefusesUncoveredInterval) {
  PropagatorOptions po;
  const ImuPropagator prop(po);
  ImuBuffer buf;
  ImuSample s0, s1;
  s0.t_s = 0.0;
  s1.t_s = 0.005;
  s0.accel_m_s2 = s1.accel_m_s2 = Vec3(0, 0, 9.81);
  buf.push(s0);
  buf.push(s1);
  std::mt19937 rng(2);
  FilterState st = randomState(rng, 0);
  const FilterState before = st;
  std::string why;
  EXPECT_FALSE(propagateTo(prop, buf, 0.01, &st, &why));
  EXPECT_FALSE(why.empty());
  EXPECT_EQ((st.P - before.P).norm(), 0.0);
}

TEST(FilterPropagation, CloneJacobianCopiesPoseBlocks) {
  std::mt19937 rng(4);
  FilterState s = randomState(rng, 2);
  s.imu.q_w_b = Quaternion::exp(Vec3(0.1, 0.2, 0.3));
  s.imu.p_b_in_w = Vec3(1, 2, 3);
  const Eigen::MatrixXd P0 = s.P;
  const int n = s.dim();
  augmentClone(7, &s);
  ASSERT_EQ(s.dim(), n + 6);
  ASSERT_TRUE(s.consistent());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n + 6, n);
  J.topRows(n).setIdentity();
  J.block<3, 3>(n, kErrTheta).setIdentity();
  J.block<3, 3>(n + 3, kErrPos).setIdentity();
  EXPECT_LT((s.P - J * P0 * J.transpose()).norm(), 1e-15);
  EXPECT_EQ(s.clones.back().id, 7u);
  EXPECT_LT((s.clones.back().p_b_in_w - Vec3(1, 2, 3)).norm(), 1e-15);
  // Removing it restores the original covariance.
  removeClone(2, &s);
  EXPECT_LT((s.P - P0).norm(), 1e-15);
}
