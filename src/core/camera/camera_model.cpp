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
  // Gauss-Newton on distortNormalized(x) = target, starting from the distorted point itself:
  // quadratic convergence, a handful of iterations over the whole EuRoC image.
  Eigen::Vector2d x = target;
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

bool CameraModel::backProject(const Eigen::Vector2d& px, Vec3* ray) const {
  Eigen::Vector2d uv;
  if (!undistort(px, &uv)) return false;
  *ray = Vec3(uv.x(), uv.y(), 1.0);
  return true;
}

}  // namespace mono_msckf
