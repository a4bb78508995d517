// Camera model: round trips, agreement with OpenCV's projection and undistortion, Jacobians.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <opencv2/calib3d.hpp>

#include "support/camera_fixtures.h"
#include "support/frontend_test_data.h"
#include "mono_msckf/core/camera/camera_model.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

CameraModel eurocCamera() { return test::eurocCalibration().cameraModel(); }

CameraModel fisheyeCamera() { return test::wideFisheyeModel(); }

double roundTripMaxError(const CameraModel& cam, int step, int* failures) {
  double max_err = 0.0;
  *failures = 0;
  for (int v = 0; v < cam.height(); v += step) {
    for (int u = 0; u < cam.width(); u += step) {
      const Eigen::Vector2d px(u + 0.25, v + 0.75);
      Eigen::Vector2d uv;
      if (!cam.undistort(px, &uv)) {
        ++*failures;
        continue;
      }
      max_err = std::max(max_err, (cam.distort(uv) - px).norm());
    }
  }
  return max_err;
}

}  // namespace

TEST(CameraModel, RadtanRoundTripOverEurocImageWithin1e6Px) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const CameraModel cam = eurocCamera();
  ASSERT_EQ(cam.validate(), "");
  int failures = 0;
  const double err = roundTripMaxError(cam, 2, &failures);
  std::printf("[measured] radtan (EuRoC cam0) distort(undistort(px)) max error over the image: %.3g px\n", err);
  EXPECT_EQ(failures, 0);
  EXPECT_LT(err, 1e-6);
}

TEST(CameraModel, EquidistantRoundTripWithin1e6Px) {
  const CameraModel cam = fisheyeCamera();
  ASSERT_EQ(cam.validate(), "");
  int failures = 0;
  const double err = roundTripMaxError(cam, 2, &failures);
  std::printf("[measured] equidistant distort(undistort(px)) max error over the image: %.3g px\n", err);
  EXPECT_EQ(failures, 0);
  EXPECT_LT(err, 1e-6);
}

TEST(CameraModel, ProjectionMatchesOpenCv) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  // Forward model identical to cv::projectPoints / cv::fisheye::projectPoints.
  for (const CameraModel& cam : {eurocCamera(), fisheyeCamera()}) {
    std::vector<cv::Point3d> pts;
    for (double x = -0.8; x <= 0.8; x += 0.1)
      for (double y = -0.5; y <= 0.5; y += 0.1) pts.emplace_back(x, y, 1.0);
    std::vector<cv::Point2d> ref;
    const cv::Mat rvec = cv::Mat::zeros(3, 1, CV_64F), tvec = cv::Mat::zeros(3, 1, CV_64F);
    if (cam.model() == DistortionModel::kRadTan)
      cv::projectPoints(pts, rvec, tvec, cam.cvK(), cam.cvDistortion(), ref);
    else
      cv::fisheye::projectPoints(pts, ref, rvec, tvec, cam.cvK(), cam.cvDistortion());
    double max_err = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      Eigen::Vector2d px;
      ASSERT_TRUE(cam.project(Vec3(pts[i].x, pts[i].y, pts[i].z), &px));
      max_err = std::max(max_err, (px - Eigen::Vector2d(ref[i].x, ref[i].y)).norm());
    }
    std::printf("[measured] %s projection vs OpenCV: max %.3g px\n", toString(cam.model()), max_err);
    EXPECT_LT(max_err, 1e-9);
  }
}

TEST(CameraModel, UndistortMatchesOpenCvUndistortPoints) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const CameraModel cam = eurocCamera();
  std::vector<cv::Point2d> px;
  for (int v = 0; v < cam.height(); v += 8)
    for (int u = 0; u < cam.width(); u += 8) px.emplace_back(u, v);
  // OpenCV with enough iterations to converge (its default of 5 leaves ~0.1 px at the corners).
  std::vector<cv::Point2d> ref_conv, ref_default;
  cv::undistortPoints(px, ref_conv, cam.cvK(), cam.cvDistortion(), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  cv::undistortPoints(px, ref_default, cam.cvK(), cam.cvDistortion());
  double max_conv = 0.0, max_default = 0.0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.undistort(Eigen::Vector2d(px[i].x, px[i].y), &uv));
    max_conv = std::max(max_conv, cam.fx() * (uv - Eigen::Vector2d(ref_conv[i].x, ref_conv[i].y)).norm());
    max_default = std::max(max_default, cam.fx() * (uv - Eigen::Vector2d(ref_default[i].x, ref_default[i].y)).norm());
  }
  std::printf("[measured] undistort vs cv::undistortPoints (converged): max %.3g px (x fx); vs its 5-iteration "
              "default: max %.3g px\n", max_conv, max_default);
  EXPECT_LT(max_conv, 1e-6);
  EXPECT_LT(max_default, 5.0);  // the default is an approximation, only a sanity bound

  // Equidistant against cv::fisheye::undistortPoints.
  const CameraModel fe = fisheyeCamera();
  std::vector<cv::Point2d> ref_fe;
  cv::fisheye::undistortPoints(px, ref_fe, fe.cvK(), fe.cvDistortion());
  double max_fe = 0.0;
  for (std::size_t i = 0; i < px.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(fe.undistort(Eigen::Vector2d(px[i].x, px[i].y), &uv));
    max_fe = std::max(max_fe, fe.fx() * (uv - Eigen::Vector2d(ref_fe[i].x, ref_fe[i].y)).norm());
  }
  std::printf("[measured] equidistant undistort vs cv::fisheye::undistortPoints: max %.3g px (x fx)\n", max_fe);
  EXPECT_LT(max_fe, 1e-3);
}

TEST(CameraModel, ProjectionJacobianMatchesNumeric) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  for (const CameraModel& cam : {eurocCamera(), fisheyeCamera()}) {
    double max_rel = 0.0;
    for (const Vec3& p : {Vec3(0.3, -0.2, 2.0), Vec3(-0.9, 0.5, 1.5), Vec3(0.01, 0.02, 0.7), Vec3(0, 0, 3)}) {
      Eigen::Vector2d px;
      Eigen::Matrix<double, 2, 3> J;
      ASSERT_TRUE(cam.project(p, &px, &J));
      Eigen::Matrix<double, 2, 3> Jn;
      for (int k = 0; k < 3; ++k) {
        Vec3 d = Vec3::Zero();
        d[k] = 1e-6;
        Eigen::Vector2d a, b;
        cam.project(p + d, &a);
        cam.project(p - d, &b);
        Jn.col(k) = (a - b) / 2e-6;
      }
      max_rel = std::max(max_rel, (J - Jn).norm() / Jn.norm());
    }
    std::printf("[measured] %s d px / d p_c relative error vs central differences: %.3g\n", toString(cam.model()),
                max_rel);
    EXPECT_LT(max_rel, 1e-6);
  }
}

TEST(CameraModel, RejectsPointsBehindAndBadParameters) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const CameraModel cam = eurocCamera();
  Eigen::Vector2d px;
  EXPECT_FALSE(cam.project(Vec3(0, 0, -1), &px));
  EXPECT_FALSE(cam.project(Vec3(0, 0, 0), &px));
  EXPECT_FALSE(cam.project(Vec3(NAN, 0, 1), &px));
  Eigen::Vector2d uv;
  EXPECT_FALSE(cam.undistort(Eigen::Vector2d(NAN, 1), &uv));
  EXPECT_NE(CameraModel(DistortionModel::kRadTan, Eigen::Vector4d(-1, 1, 300, 200), Eigen::Vector4d::Zero(), 752, 480)
                .validate(), "");
  EXPECT_NE(CameraModel(DistortionModel::kRadTan, Eigen::Vector4d(400, 400, 300, 200), Eigen::Vector4d::Zero(), 0, 480)
                .validate(), "");
}

// Online calibration: d px / d theta against central differences, both distortion models, over
// the whole image (points undistorted from a pixel grid).
TEST(CameraModel, ParameterJacobianMatchesNumeric) {
  for (const CameraModel& cam : {eurocCamera(), fisheyeCamera()}) {
    double max_rel = 0.0;
    for (int v = 10; v < cam.height(); v += 90) {
      for (int u = 10; u < cam.width(); u += 120) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(cam.undistort(Eigen::Vector2d(u, v), &uv));
        const Mat28 J = cam.parameterJacobian(uv);
        for (int j = 0; j < cam.numParameters(); ++j) {
          const double h = test::parameterStep(j);
          const Eigen::Vector2d num =
              (test::withParameterShift(cam, j, h).distort(uv) - test::withParameterShift(cam, j, -h).distort(uv)) /
              (2.0 * h);
          max_rel = std::max(max_rel, (J.col(j) - num).norm() / std::max(1.0, num.norm()));
        }
      }
    }
    std::printf("[camera] %s: d px / d theta, max error vs numeric %.2e (relative, floor 1)\n",
                toString(cam.model()), max_rel);
    EXPECT_LT(max_rel, 1e-5) << toString(cam.model());
  }
}

TEST(CameraModel, UndistortNearAgreesWithUndistortAfterTheParametersMove) {
  for (const CameraModel& cam : {eurocCamera(), fisheyeCamera()}) {
    CameraModel moved = cam;
    CameraParameters t = cam.parameters();
    t.head<4>() += Eigen::Vector4d(0.02 * t[0], -0.015 * t[1], 3.0, -2.0);  // 2 % focal, 3 px centre
    t[4] += 0.01;
    moved.setParameters(t);
    double max_err = 0.0;
    for (int v = 5; v < cam.height(); v += 47) {
      for (int u = 5; u < cam.width(); u += 61) {
        const Eigen::Vector2d px(u, v);
        Eigen::Vector2d before, near, scratch;
        ASSERT_TRUE(cam.undistort(px, &before));
        ASSERT_TRUE(moved.undistortNear(px, before, &near));
        ASSERT_TRUE(moved.undistort(px, &scratch));
        max_err = std::max(max_err, (moved.distort(near) - px).norm());
        EXPECT_LT((near - scratch).norm(), 1e-9);
      }
    }
    EXPECT_LT(max_err, 1e-8) << toString(cam.model());
  }
}

TEST(CameraModel, DistortionMonotonicOverImage) {
  EXPECT_TRUE(eurocCamera().distortionMonotonicOverImage());
  EXPECT_TRUE(fisheyeCamera().distortionMonotonicOverImage());
  // k1 = -0.6 folds radtan back at r^2 = 1/1.8, inside EuRoC's corner (r ~ 0.97 distorted).
  CameraModel folded = eurocCamera();
  CameraParameters t = folded.parameters();
  t[4] = -0.6;
  t[5] = 0.0;
  folded.setParameters(t);
  EXPECT_FALSE(folded.distortionMonotonicOverImage());
  CameraModel fish = fisheyeCamera();
  t = fish.parameters();
  t[4] = -0.5;  // theta_d = theta (1 - 0.5 theta^2 + ...): turns at ~47 deg
  fish.setParameters(t);
  EXPECT_FALSE(fish.distortionMonotonicOverImage());
}
