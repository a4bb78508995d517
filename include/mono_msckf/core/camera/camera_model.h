// Pinhole camera with radial-tangential (EuRoC, Kalibr "radtan") or equidistant (Kalibr
// "equidistant", OpenCV fisheye) distortion.
//
// Coordinates: a camera-frame point p_c = (X, Y, Z), Z forward; normalized coordinates
// uv_norm = (X/Z, Y/Z) (undistorted); pixel px = K * distort(uv_norm), origin at the centre of the
// top-left pixel (OpenCV convention).
//  radtan:  r2 = x^2 + y^2, x_d = x (1 + k1 r2 + k2 r2^2) + 2 p1 x y + p2 (r2 + 2 x^2), y_d likewise
//           with p1 <-> p2 roles swapped; coefficients [k1, k2, p1, p2].
//  equidistant: theta = atan(r), theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//           (x_d, y_d) = theta_d / r (x, y); coefficients [k1, k2, k3, k4].
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

enum class DistortionModel { kNone, kRadTan, kEquidistant };
const char* toString(DistortionModel m);

// Calibration parameters theta = [fx, fy, cx, cy, d0, d1, d2, d3]: px, then the four distortion
// coefficients in the order above (unused for kNone, which has 4 parameters).
using CameraParameters = Eigen::Matrix<double, 8, 1>;
using Mat28 = Eigen::Matrix<double, 2, 8>;

class CameraModel {
 public:
  CameraModel() = default;
  // intrinsics = [fx, fy, cx, cy] (px); distortion: 4 coefficients (ignored for kNone).
  CameraModel(DistortionModel model, const Eigen::Vector4d& intrinsics, const Eigen::Vector4d& distortion,
              int width_px, int height_px);

  // Empty when usable, else names the bad field (non-finite or non-positive focal, size...).
  std::string validate() const;

  DistortionModel model() const { return model_; }
  const Eigen::Vector4d& intrinsics() const { return intrinsics_; }
  const Eigen::Vector4d& distortion() const { return distortion_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return intrinsics_[0]; }
  double fy() const { return intrinsics_[1]; }
  double cx() const { return intrinsics_[2]; }
  double cy() const { return intrinsics_[3]; }
  Eigen::Matrix3d K() const;
  cv::Mat cvK() const;          // 3x3 CV_64F
  cv::Mat cvDistortion() const;  // 1x4 CV_64F (OpenCV's order is the same for both models)

  // Normalized (undistorted) -> distorted pixel. J (optional) = d px / d uv_norm.
  Eigen::Vector2d distort(const Eigen::Vector2d& uv_norm, Eigen::Matrix2d* J = nullptr) const;
  // Pixel -> normalized undistorted coordinates by Gauss-Newton on distort(); false when it does not
  // converge to 1e-9 px (far outside the calibrated field of view).
  bool undistort(const Eigen::Vector2d& px, Eigen::Vector2d* uv_norm) const;
  // Camera-frame point -> pixel; J (optional) = d px / d p_c. False when Z <= 1e-6 (behind camera).
  bool project(const Vec3& p_c, Eigen::Vector2d* px, Eigen::Matrix<double, 2, 3>* J = nullptr) const;
  // Unit-depth ray (x, y, 1) of a pixel.
  bool backProject(const Eigen::Vector2d& px, Vec3* ray) const;
  // undistort() by Gauss-Newton from a nearby guess (the undistortion of px under slightly different
  // parameters): two or three iterations instead of a solve from scratch.
  bool undistortNear(const Eigen::Vector2d& px, const Eigen::Vector2d& guess, Eigen::Vector2d* uv_norm) const;

  // Online calibration. numParameters(): 4 for kNone, else 8 (columns and entries beyond are zero).
  int numParameters() const { return model_ == DistortionModel::kNone ? 4 : 8; }
  CameraParameters parameters() const;
  void setParameters(const CameraParameters& theta);
  // d px / d theta of distort() at uv_norm.
  Mat28 parameterJacobian(const Eigen::Vector2d& uv_norm) const;
  // False when the radial distortion folds back (its derivative along the radius reaches zero)
  // anywhere out to the farthest image corner: the calibration no longer maps the image one-to-one.
  bool distortionMonotonicOverImage() const;

  bool inImage(const Eigen::Vector2d& px, double margin_px = 0.0) const {
    return px.x() >= margin_px && px.y() >= margin_px && px.x() <= width_ - 1 - margin_px &&
           px.y() <= height_ - 1 - margin_px;
  }

 private:
  // Distortion in normalized coordinates, with its 2x2 Jacobian.
  Eigen::Vector2d distortNormalized(const Eigen::Vector2d& x, Eigen::Matrix2d* J) const;
  bool undistortEquidistant(const Eigen::Vector2d& target, Eigen::Vector2d* uv_norm) const;
  // Gauss-Newton on distortNormalized(x) = target from x0.
  bool solveDistortion(const Eigen::Vector2d& target, const Eigen::Vector2d& x0, Eigen::Vector2d* uv_norm) const;

  DistortionModel model_ = DistortionModel::kNone;
  Eigen::Vector4d intrinsics_ = Eigen::Vector4d(1.0, 1.0, 0.0, 0.0);
  Eigen::Vector4d distortion_ = Eigen::Vector4d::Zero();
  int width_ = 0;
  int height_ = 0;
};

}  // namespace mono_msckf
