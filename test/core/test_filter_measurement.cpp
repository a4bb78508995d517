// Numerical vs analytic Jacobians of the measurement model, with the error conventions of
// filter/state.h (world-frame clone rotation error, body-frame extrinsic rotation error).
#include <algorithm>
#include <cmath>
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

// FEJ for a landmark: the Jacobian at the first estimates (clone pose, point) times the depth ratio,
// so the unobservable directions (global position, yaw) stay in the nullspace while the projection
// has the sensitivity (1 / depth) of the point's current depth (filter/measurement.h).
TEST(FilterMeasurement, FejJacobiansAreTheFirstEstimatesScaledToTheCurrentDepth) {
  std::mt19937 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  double worst_scale = 0.0, worst_null = 0.0, worst_msckf = 0.0, unscaled_depth_err = 0.0, scaled_depth_err = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    Scene s = randomSetup(rng);
    s.c.q_w_b_fej = Quaternion::exp(0.02 * Vec3(N(rng), N(rng), N(rng))) * s.c.q_w_b;
    s.c.p_b_in_w_fej = s.c.p_b_in_w + 0.05 * Vec3(N(rng), N(rng), N(rng));
    const CameraPose cam = cameraPose(s.c, s.e);
    const Vec3 p_lin = s.pf + 0.3 * (s.pf - cam.p_c_in_w).normalized();  // first estimate, deeper
    ObservationJacobian J, Jc, Jl;
    const Eigen::Vector2d z(0.01, -0.02);
    ASSERT_TRUE(observeFej(s.c, s.e, s.pf, z, &J, &p_lin));
    ASSERT_TRUE(observe(s.c, s.e, s.pf, z, &Jc));
    Clone lin = s.c;
    lin.q_w_b = s.c.q_w_b_fej;
    lin.p_b_in_w = s.c.p_b_in_w_fej;
    ASSERT_TRUE(observe(lin, s.e, p_lin, z, &Jl));
    EXPECT_LT((J.residual - Jc.residual).norm(), 1e-15);  // residual at the current estimate
    EXPECT_NEAR(J.depth_m, Jc.depth_m, 1e-12);
    // One scalar times the first-estimate Jacobian: the depth ratio.
    const double s_expected = Jl.depth_m / Jc.depth_m;
    worst_scale = std::max({worst_scale, (J.H_clone - s_expected * Jl.H_clone).norm() / J.H_clone.norm(),
                            (J.H_feature - s_expected * Jl.H_feature).norm() / J.H_feature.norm(),
                            (J.H_extrinsic - s_expected * Jl.H_extrinsic).norm() / J.H_extrinsic.norm()});
    // An MSCKF feature (no first estimate of its own): the first-estimate Jacobian as it is.
    ObservationJacobian Jm, Jm_lin;
    ASSERT_TRUE(observeFej(s.c, s.e, s.pf, z, &Jm));
    ASSERT_TRUE(observe(lin, s.e, s.pf, z, &Jm_lin));
    worst_msckf = std::max({worst_msckf, (Jm.H_clone - Jm_lin.H_clone).norm(), (Jm.H_feature - Jm_lin.H_feature).norm(),
                            (Jm.H_extrinsic - Jm_lin.H_extrinsic).norm(), (Jm.residual - Jc.residual).norm()});
    // Unobservable directions at the first estimates: global translation t and yaw about world z.
    const Vec3 t(N(rng), N(rng), N(rng));
    const Vec3 ez = Vec3::UnitZ();
    Eigen::Matrix<double, 6, 1> n_clone;
    n_clone << ez, ez.cross(s.c.p_b_in_w_fej);
    worst_null = std::max({worst_null, (J.H_clone.rightCols<3>() * t + J.H_feature * t).norm(),
                           (J.H_clone * n_clone + J.H_feature * ez.cross(p_lin)).norm()});
    // A first estimate that differs only in depth, along the current ray: the translation columns
    // (lever arm, clone position, point) are then exactly the current ones, unscaled they are not.
    ObservationJacobian Jd, Jd_lin;
    Scene cur = s;
    cur.c.q_w_b_fej = cur.c.q_w_b;
    cur.c.p_b_in_w_fej = cur.c.p_b_in_w;
    ASSERT_TRUE(observeFej(cur.c, cur.e, cur.pf, z, &Jd, &p_lin));
    ASSERT_TRUE(observe(cur.c, cur.e, p_lin, z, &Jd_lin));
    auto translation_cols = [](const ObservationJacobian& j) {
      Eigen::Matrix<double, 2, 9> t;
      t << j.H_extrinsic.rightCols<3>(), j.H_clone.rightCols<3>(), j.H_feature;
      return t;
    };
    const double ref = translation_cols(Jc).norm();
    scaled_depth_err = std::max(scaled_depth_err, (translation_cols(Jd) - translation_cols(Jc)).norm() / ref);
    unscaled_depth_err = std::max(unscaled_depth_err, (translation_cols(Jd_lin) - translation_cols(Jc)).norm() / ref);
  }
  std::printf("[fej] scale %.1e, nullspace %.1e; translation columns of a point first seen deeper vs the current "
              "ones: %.1e (unscaled %.3f)\n", worst_scale, worst_null, scaled_depth_err, unscaled_depth_err);
  EXPECT_LT(worst_scale, 1e-12);
  EXPECT_LT(worst_null, 1e-9);
  EXPECT_LT(worst_msckf, 1e-12);
  EXPECT_LT(scaled_depth_err, 1e-10);
  EXPECT_GT(unscaled_depth_err, 0.05);  // the setup does tell them apart
}
