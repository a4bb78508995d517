// Numerical vs analytic Jacobians of the measurement model, with the error conventions of
// filter/state.h (world-frame clone rotation error, body-frame extrinsic rotation error).
#include <algorithm>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "mono_msckf/core/filter/measurement.h"
#include "mono_msckf/core/camera/camera_model.h"
#include "support/camera_fixtures.h"

using namespace mono_msckf;

namespace {
struct Scene {
  Clone c;
  Extrinsics e;
  Vec3 pf;
};

Scene randomSetup(std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  Scene s;
  s.c.q_w_b = Quaternion::exp(Vec3(N(rng), N(rng), N(rng)));
  s.c.p_b_in_w = Vec3(N(rng), N(rng), N(rng));
  s.e.q_b_c = Quaternion::exp(0.5 * Vec3(N(rng), N(rng), N(rng)));
  s.e.p_c_in_b = 0.1 * Vec3(N(rng), N(rng), N(rng));
  const CameraPose cam = cameraPose(s.c, s.e);
  const Vec3 p_in_c(0.3 * N(rng), 0.3 * N(rng), 2.0 + 4.0 * std::abs(N(rng)) / 3.0);
  s.pf = cam.R_w_c * p_in_c + cam.p_c_in_w;
  return s;
}
}  // namespace

TEST(FilterMeasurement, AnalyticJacobiansMatchNumerical) {
  std::mt19937 rng(3);
  const double h = 1e-6;
  double worst = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const Scene s = randomSetup(rng);
    ObservationJacobian J;
    const Eigen::Vector2d z(0.0, 0.0);
    ASSERT_TRUE(observe(s.c, s.e, s.pf, z, &J));
    Eigen::Vector2d h0;
    ASSERT_TRUE(project(s.c, s.e, s.pf, &h0));
    EXPECT_NEAR((z - h0 - J.residual).norm(), 0.0, 1e-15);
    Mat26 Nc, Ne;
    Mat23 Nf;
    for (int i = 0; i < 3; ++i) {
      const Vec3 d = Vec3::Unit(i) * h;
      Eigen::Vector2d hp, hm;
      Clone cp = s.c, cm = s.c;  // clone rotation: q_true = Exp(dtheta) (x) q
      cp.q_w_b = Quaternion::exp(d) * s.c.q_w_b;
      cm.q_w_b = Quaternion::exp(-d) * s.c.q_w_b;
      project(cp, s.e, s.pf, &hp);
      project(cm, s.e, s.pf, &hm);
      Nc.col(i) = (hp - hm) / (2 * h);
      cp = s.c;
      cm = s.c;
      cp.p_b_in_w += d;
      cm.p_b_in_w -= d;
      project(cp, s.e, s.pf, &hp);
      project(cm, s.e, s.pf, &hm);
      Nc.col(3 + i) = (hp - hm) / (2 * h);
      Extrinsics ep = s.e, em = s.e;  // extrinsic rotation: q_b_c_true = Exp(dtheta_bc) (x) q_b_c
      ep.q_b_c = Quaternion::exp(d) * s.e.q_b_c;
      em.q_b_c = Quaternion::exp(-d) * s.e.q_b_c;
      project(s.c, ep, s.pf, &hp);
      project(s.c, em, s.pf, &hm);
      Ne.col(i) = (hp - hm) / (2 * h);
      ep = s.e;
      em = s.e;
      ep.p_c_in_b += d;
      em.p_c_in_b -= d;
      project(s.c, ep, s.pf, &hp);
      project(s.c, em, s.pf, &hm);
      Ne.col(3 + i) = (hp - hm) / (2 * h);
      project(s.c, s.e, s.pf + d, &hp);
      project(s.c, s.e, s.pf - d, &hm);
      Nf.col(i) = (hp - hm) / (2 * h);
    }
    const double e1 = (Nc - J.H_clone).norm() / J.H_clone.norm();
    const double e2 = (Ne - J.H_extrinsic).norm() / J.H_extrinsic.norm();
    const double e3 = (Nf - J.H_feature).norm() / J.H_feature.norm();
    worst = std::max({worst, e1, e2, e3});
    EXPECT_LT(e1, 1e-6);
    EXPECT_LT(e2, 1e-6);
    EXPECT_LT(e3, 1e-6);
  }
  std::printf("[jacobians] worst relative difference analytic vs numerical over 50 random poses: %.2e\n", worst);
}

TEST(FilterMeasurement, PointBehindCameraIsRejected) {
  std::mt19937 rng(5);
  const Scene s = randomSetup(rng);
  const CameraPose cam = cameraPose(s.c, s.e);
  const Vec3 behind = cam.R_w_c * Vec3(0.1, 0.1, -2.0) + cam.p_c_in_w;
  ObservationJacobian J;
  EXPECT_FALSE(observe(s.c, s.e, behind, Eigen::Vector2d::Zero(), &J));
}

// The normalized residual u(px; theta) - pi(p_c) of a fixed pixel: with theta_true = theta +
// dtheta it is H_theta dtheta to first order, i.e. H_theta = -d u(px; theta) / d theta.
TEST(FilterMeasurement, IntrinsicJacobianMatchesNumericalUndistortion) {
  for (const CameraModel& cam : {test::eurocCam0Model(), test::wideFisheyeModel()}) {
    double worst = 0.0;
    for (int v = 20; v < 480; v += 110) {
      for (int u = 20; u < 752; u += 140) {
        const Eigen::Vector2d px(u, v);
        Eigen::Vector2d uv;
        ASSERT_TRUE(cam.undistort(px, &uv));
        const Mat28 H = intrinsicJacobian(cam, uv);
        for (int j = 0; j < cam.numParameters(); ++j) {
          const double h = test::parameterStep(j);
          Eigen::Vector2d ua, ub;
          ASSERT_TRUE(test::withParameterShift(cam, j, h).undistort(px, &ua));
          ASSERT_TRUE(test::withParameterShift(cam, j, -h).undistort(px, &ub));
          const Eigen::Vector2d num = -(ua - ub) / (2.0 * h);
          worst = std::max(worst, (H.col(j) - num).norm() / std::max(1e-3, num.norm()));
        }
      }
    }
    std::printf("[jacobians] %s intrinsics: worst relative difference analytic vs numerical %.2e\n",
                toString(cam.model()), worst);
    EXPECT_LT(worst, 1e-5) << toString(cam.model());
  }
}
