// Hamilton quaternion / SO(3) helpers: algebraic properties and agreement with Eigen.
#include <random>

#include <gtest/gtest.h>

#include "mono_msckf/core/math/quaternion.h"

using namespace mono_msckf;

namespace {
Quaternion randomQuaternion(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Quaternion(n(rng), n(rng), n(rng), n(rng)).normalized();
}
Vec3 randomVec(std::mt19937& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return Vec3(u(rng), u(rng), u(rng));
}
}  // namespace

TEST(Quaternion, RotationMatrixIsAHomomorphism) {
  std::mt19937 rng(1);
  double worst = 0.0;
  for (int i = 0; i < 1000; ++i) {
    const Quaternion p = randomQuaternion(rng), q = randomQuaternion(rng);
    const Mat3 lhs = (p * q).toRotationMatrix();
    const Mat3 rhs = p.toRotationMatrix() * q.toRotationMatrix();
    worst = std::max(worst, (lhs - rhs).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-14);
}

TEST(Quaternion, RotationMatrixIsOrthonormalWithUnitDeterminant) {
  std::mt19937 rng(2);
  for (int i = 0; i < 200; ++i) {
    const Mat3 R = randomQuaternion(rng).toRotationMatrix();
    EXPECT_LT((R * R.transpose() - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  }
}

TEST(Quaternion, AgreesWithEigenHamiltonConvention) {
  std::mt19937 rng(3);
  for (int i = 0; i < 500; ++i) {
    const Quaternion p = randomQuaternion(rng), q = randomQuaternion(rng);
    EXPECT_LT((p.toRotationMatrix() - p.toEigen().toRotationMatrix()).norm(), 1e-14);
    const Eigen::Quaterniond e = p.toEigen() * q.toEigen();
    const Quaternion pq = p * q;
    EXPECT_NEAR(pq.w(), e.w(), 1e-15);
    EXPECT_LT((pq.vec() - e.vec()).norm(), 1e-15);
    const Vec3 v = randomVec(rng, 3.0);
    EXPECT_LT((p.rotate(v) - p.toEigen() * v).norm(), 1e-14);
  }
}

TEST(Quaternion, ExpLogRoundTrip) {
  std::mt19937 rng(4);
  for (int i = 0; i < 1000; ++i) {
    const Quaternion q = randomQuaternion(rng);
    const Quaternion back = Quaternion::exp(q.log());
    EXPECT_LT(angleBetween(q, back), 1e-12);
    // log(exp(phi)) = phi for |phi| < pi, including tiny angles.
    const double scale = (i % 3 == 0) ? 1e-9 : 3.0;
    Vec3 phi = randomVec(rng, scale);
    if (phi.norm() >= M_PI) phi *= 3.0 / phi.norm();
    EXPECT_LT((Quaternion::exp(phi).log() - phi).norm(), 1e-12 * std::max(1.0, phi.norm()));
  }
}

TEST(Quaternion, ExpMatchesRodriguesAndEigenAngleAxis) {
  std::mt19937 rng(5);
  for (int i = 0; i < 200; ++i) {
    const Vec3 phi = randomVec(rng, 2.0);
    const Mat3 R = Quaternion::exp(phi).toRotationMatrix();
    EXPECT_LT((R - expSO3(phi)).norm(), 1e-13);
    EXPECT_LT((R - Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix()).norm(), 1e-13);
    EXPECT_LT((logSO3(R) - phi).norm(), 1e-12);
  }
}

TEST(Quaternion, FromRotationMatrixInvertsToRotationMatrix) {
  std::mt19937 rng(6);
  for (int i = 0; i < 1000; ++i) {
    const Quaternion q = randomQuaternion(rng);
    const Quaternion back = Quaternion::fromRotationMatrix(q.toRotationMatrix());
    EXPECT_LT(angleBetween(q, back), 1e-12);
  }
  // Near 180 deg, where naive trace-based formulas break down.
  const Quaternion half_turn = Quaternion::exp(Vec3(0.0, M_PI - 1e-9, 0.0));
  EXPECT_LT(angleBetween(half_turn, Quaternion::fromRotationMatrix(half_turn.toRotationMatrix())), 1e-8);
}

TEST(Quaternion, SmallAngleErrorIsWorldFrameLeftPerturbation) {
  // Paper eq. 12-16: q_true = dq (x) q_est  <=>  R_true = (I + [dtheta x]) R_est to first order.
  std::mt19937 rng(7);
  const Quaternion q_est = randomQuaternion(rng);
  const Vec3 dtheta = randomVec(rng, 1e-4);
  const Quaternion q_true = Quaternion::fromSmallAngle(dtheta) * q_est;
  const Mat3 predicted = (Mat3::Identity() + skew(dtheta)) * q_est.toRotationMatrix();
  EXPECT_LT((q_true.toRotationMatrix() - predicted).norm(), 1e-7);  // second order in |dtheta|
  EXPECT_LT(((q_true * q_est.inverse()).log() - dtheta).norm(), 1e-11);
}

TEST(Quaternion, SkewIsCrossProductAndVeeInvertsIt) {
  const Vec3 a(0.3, -1.2, 2.0), b(-0.7, 0.4, 1.1);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-15);
  EXPECT_LT((vee(skew(a)) - a).norm(), 1e-15);
}

TEST(Quaternion, LeftJacobianLinearizesExp) {
  std::mt19937 rng(8);
  for (int i = 0; i < 100; ++i) {
    const Vec3 phi = randomVec(rng, 1.5);
    const Vec3 d = randomVec(rng, 1e-6);
    const Mat3 lhs = expSO3(phi + d);
    const Mat3 rhs = expSO3(leftJacobianSO3(phi) * d) * expSO3(phi);
    EXPECT_LT((lhs - rhs).norm(), 1e-11);
  }
}
