#include "mono_msckf/core/camera/camera_model.h"

#include <cmath>
#include <sstream>

namespace mono_msckf {

const char* toString(DistortionModel m) {
  switch (m) {
    case DistortionModel::kNone: return "none";
    case DistortionModel::kRadTan: return "radtan";
    case DistortionModel::kEquidistant: return "equidistant";
  }
  return "unknown";
}

CameraModel::CameraModel(DistortionModel model, const Eigen::Vector4d& intrinsics,
                         const Eigen::Vector4d& distortion, int width_px, int height_px)
    : model_(model), intrinsics_(intrinsics), distortion_(distortion), width_(width_px), height_(height_px) {
  if (model_ == DistortionModel::kNone) distortion_.setZero();
}

std::string CameraModel::validate() const {
  if (!intrinsics_.allFinite()) return "camera intrinsics: not finite";
  if (!(fx() > 0.0) || !(fy() > 0.0)) return "camera intrinsics: focal lengths must be > 0";
  if (!distortion_.allFinite()) return "camera distortion: not finite";
  if (width_ <= 0 || height_ <= 0) return "camera resolution: must be > 0";
  if (cx() < 0.0 || cy() < 0.0 || cx() > width_ || cy() > height_)
    return "camera intrinsics: principal point outside the image";
  return std::string();
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx(), 0.0, cx(), 0.0, fy(), cy(), 0.0, 0.0, 1.0;
  return k;
}

cv::Mat CameraModel::cvK() const {
  return (cv::Mat_<double>(3, 3) << fx(), 0.0, cx(), 0.0, fy(), cy(), 0.0, 0.0, 1.0);
}

cv::Mat CameraModel::cvDistortion() const {
  return (cv::Mat_<double>(1, 4) << distortion_[0], distortion_[1], distortion_[2], distortion_[3]);
}

Eigen::Vector2d CameraModel::distortNormalized(const Eigen::Vector2d& p, Eigen::Matrix2d* J) const {
  const double x = p.x(), y = p.y();
  switch (model_) {
    case DistortionModel::kNone:
      if (J) J->setIdentity();
      return p;
    case DistortionModel::kRadTan: {
      const double k1 = distortion_[0], k2 = distortion_[1], p1 = distortion_[2], p2 = distortion_[3];
      const double r2 = x * x + y * y;
      const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
      const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
      const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
      if (J) {
        const double dradial_dr2 = k1 + 2.0 * k2 * r2;
        const double drad_dx = dradial_dr2 * 2.0 * x, drad_dy = dradial_dr2 * 2.0 * y;
        (*J)(0, 0) = radial + x * drad_dx + 2.0 * p1 * y + 6.0 * p2 * x;
        (*J)(0, 1) = x * drad_dy + 2.0 * p1 * x + 2.0 * p2 * y;
        (*J)(1, 0) = y * drad_dx + 2.0 * p1 * x + 2.0 * p2 * y;
        (*J)(1, 1) = radial + y * drad_dy + 6.0 * p1 * y + 2.0 * p2 * x;
      }
      return Eigen::Vector2d(xd, yd);
    }
    case DistortionModel::kEquidistant: {
      const double k1 = distortion_[0], k2 = distortion_[1], k3 = distortion_[2], k4 = distortion_[3];
      const double r = std::sqrt(x * x + y * y);
      if (r < 1e-10) {  // limit r -> 0: theta_d / r -> 1
        if (J) J->setIdentity();
        return p;
      }
      const double th = std::atan(r);
      const double th2 = th * th;
      const double poly = 1.0 + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4)));
      const double thd = th * poly;
      const double s = thd / r;
      if (J) {
        const double dthd_dth = 1.0 + th2 * (3.0 * k1 + th2 * (5.0 * k2 + th2 * (7.0 * k3 + th2 * 9.0 * k4)));
        const double dth_dr = 1.0 / (1.0 + r * r);
        const double ds_dr = (dthd_dth * dth_dr * r - thd) / (r * r);
        // d(s(r) p)/dp = s I + p (ds/dr) p^T / r
        *J = s * Eigen::Matrix2d::Identity() + (ds_dr / r) * p * p.transpose();
      }
      return s * p;
    }
  }
  if (J) J->setIdentity();
  return p;
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& uv_norm, Eigen::Matrix2d* J) const {
  Eigen::Matrix2d Jd;
  const Eigen::Vector2d d = distortNormalized(uv_norm, J ? &Jd : nullptr);
  if (J) {
    J->row(0) = fx() * Jd.row(0);
    J->row(1) = fy() * Jd.row(1);
  }
  return Eigen::Vector2d(fx() * d.x() + cx(), fy() * d.y() + cy());
}

bool CameraModel::undistort(const Eigen::Vector2d& px, Eigen::Vector2d* uv_norm) const {
  if (!px.allFinite()) return false;
  const Eigen::Vector2d target((px.x() - cx()) / fx(), (px.y() - cy()) / fy());
  if (model_ == DistortionModel::kNone) {
    *uv_norm = target;
    return true;
  }
  if (model_ == DistortionModel::kEquidistant) return undistortEquidistant(target, uv_norm);
  // From the distorted point itself: quadratic convergence, a handful of iterations over the
  // whole EuRoC image.
  return solveDistortion(target, target, uv_norm);
}

bool CameraModel::undistortNear(const Eigen::Vector2d& px, const Eigen::Vector2d& guess,
                                Eigen::Vector2d* uv_norm) const {
  if (!px.allFinite()) return false;
  const Eigen::Vector2d target((px.x() - cx()) / fx(), (px.y() - cy()) / fy());
  if (model_ == DistortionModel::kNone) {
    *uv_norm = target;
    return true;
  }
  if (solveDistortion(target, guess.allFinite() ? guess : target, uv_norm)) return true;
  return undistort(px, uv_norm);
}

bool CameraModel::solveDistortion(const Eigen::Vector2d& target, const Eigen::Vector2d& x0,
                                  Eigen::Vector2d* uv_norm) const {
  Eigen::Vector2d x = x0;
  const double tol_norm = 1e-10 / std::max(fx(), fy());  // 1e-10 px
  for (int it = 0; it < 30; ++it) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d r = distortNormalized(x, &J) - target;
    if (r.norm() < tol_norm) {
      *uv_norm = x;
      return true;
    }
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) return false;
    Eigen::Vector2d step = J.inverse() * r;
    // Keep each step moderate: the distortion polynomial folds back far outside the image.
    const double n = step.norm();
    const double max_step = 0.5 * (1.0 + x.norm());
    if (n > max_step) step *= max_step / n;
    x -= step;
    if (!x.allFinite()) return false;
  }
  Eigen::Matrix2d J;
  const Eigen::Vector2d r = distortNormalized(x, &J) - target;
  if (r.norm() * std::max(fx(), fy()) < 1e-9) {
    *uv_norm = x;
    return true;
  }
  return false;
}

bool CameraModel::undistortEquidistant(const Eigen::Vector2d& target, Eigen::Vector2d* uv_norm) const {
  // The model is radial: solve the 1-D polynomial theta_d(theta) = |target| by Newton, then
  // r = tan(theta). Better conditioned than a 2-D solve near 90 deg, where tan() is steep.
  const double k1 = distortion_[0], k2 = distortion_[1], k3 = distortion_[2], k4 = distortion_[3];
  const double thd = target.norm();
  if (thd < 1e-12) {
    *uv_norm = target;
    return true;
  }
  double th = thd;
  bool converged = false;
  for (int it = 0; it < 50; ++it) {
    const double th2 = th * th;
    const double f = th * (1.0 + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4)))) - thd;
    const double df = 1.0 + th2 * (3.0 * k1 + th2 * (5.0 * k2 + th2 * (7.0 * k3 + th2 * 9.0 * k4)));
    if (!(std::abs(df) > 1e-12)) return false;
    const double step = f / df;
    th -= step;
    if (std::abs(step) < 1e-15) {
      converged = true;
      break;
    }
  }
  if (!converged || !(th > 0.0) || !(th < 0.5 * M_PI - 1e-6)) return false;  // beyond 90 deg: no pinhole ray
  *uv_norm = target * (std::tan(th) / thd);
  // Verify in pixels (Newton may stop on a wrong branch of the polynomial).
  const Eigen::Vector2d back = distortNormalized(*uv_norm, nullptr);
  return (back - target).norm() * std::max(fx(), fy()) < 1e-9;
}

bool CameraModel::project(const Vec3& p_c, Eigen::Vector2d* px, Eigen::Matrix<double, 2, 3>* J) const {
  if (!p_c.allFinite() || !(p_c.z() > 1e-6)) return false;
  const double iz = 1.0 / p_c.z();
  const Eigen::Vector2d uv(p_c.x() * iz, p_c.y() * iz);
  Eigen::Matrix2d Jd;
  *px = distort(uv, J ? &Jd : nullptr);
  if (J) {
    Eigen::Matrix<double, 2, 3> Jn;
    Jn << iz, 0.0, -uv.x() * iz, 0.0, iz, -uv.y() * iz;
    *J = Jd * Jn;
  }
  return true;
}

CameraParameters CameraModel::parameters() const {
  CameraParameters theta;
  theta << intrinsics_, distortion_;
  return theta;
}

void CameraModel::setParameters(const CameraParameters& theta) {
  intrinsics_ = theta.head<4>();
  distortion_ = model_ == DistortionModel::kNone ? Eigen::Vector4d::Zero() : Eigen::Vector4d(theta.tail<4>());
}

Mat28 CameraModel::parameterJacobian(const Eigen::Vector2d& uv_norm) const {
  const Eigen::Vector2d d = distortNormalized(uv_norm, nullptr);
  Mat28 J = Mat28::Zero();
  J(0, 0) = d.x();
  J(1, 1) = d.y();
  J(0, 2) = 1.0;
  J(1, 3) = 1.0;
  const double x = uv_norm.x(), y = uv_norm.y();
  // d (x_d, y_d) / d coefficient, then scaled by the focal lengths.
  Eigen::Matrix<double, 2, 4> Jd = Eigen::Matrix<double, 2, 4>::Zero();
  switch (model_) {
    case DistortionModel::kNone: return J;
    case DistortionModel::kRadTan: {
      const double r2 = x * x + y * y;
      Jd << x * r2, x * r2 * r2, 2.0 * x * y, r2 + 2.0 * x * x,
            y * r2, y * r2 * r2, r2 + 2.0 * y * y, 2.0 * x * y;
      break;
    }
    case DistortionModel::kEquidistant: {
      const double r = std::sqrt(x * x + y * y);
      if (r < 1e-10) break;  // theta^(2i+1) / r -> 0
      const double th = std::atan(r), th2 = th * th;
      double thp = th * th2;  // theta^3, theta^5, ...
      for (int i = 0; i < 4; ++i, thp *= th2) Jd.col(i) = (thp / r) * uv_norm;
      break;
    }
  }
  J.block<1, 4>(0, 4) = fx() * Jd.row(0);
  J.block<1, 4>(1, 4) = fy() * Jd.row(1);
  return J;
}

bool CameraModel::distortionMonotonicOverImage() const {
  if (model_ == DistortionModel::kNone) return true;
  // Farthest image corner as a distorted normalized radius.
  double rho_corner = 0.0;
  for (double u : {0.0, static_cast<double>(width_ - 1)})
    for (double v : {0.0, static_cast<double>(height_ - 1)})
      rho_corner = std::max(rho_corner, std::hypot((u - cx()) / fx(), (v - cy()) / fy()));
  // March the undistorted radius r outwards: the distorted radius rho(r) (the radial part; the
  // tangential terms are small and cannot fold the image) must increase until it reaches the corner.
  const double dr = 0.005 * std::max(rho_corner, 1e-3);
  double prev = 0.0;
  for (int i = 1; i <= 4000; ++i) {
    const double r = dr * i;
    double rho = 0.0;
    if (model_ == DistortionModel::kRadTan) {
      const double r2 = r * r;
      rho = r * (1.0 + distortion_[0] * r2 + distortion_[1] * r2 * r2);
    } else {
      const double th = std::atan(r), th2 = th * th;
      rho = th * (1.0 + th2 * (distortion_[0] + th2 * (distortion_[1] + th2 * (distortion_[2] + th2 * distortion_[3]))));
    }
    if (!(rho > prev)) return false;
    if (rho >= rho_corner) return true;
    prev = rho;
  }
  return false;  // the radial map saturates before the corner (20x its radius undistorted)
}

bool CameraModel::backProject(const Eigen::Vector2d& px, Vec3* ray) const {
  Eigen::Vector2d uv;
  if (!undistort(px, &uv)) return false;
  *ray = Vec3(uv.x(), uv.y(), 1.0);
  return true;
}

}  // namespace mono_msckf
