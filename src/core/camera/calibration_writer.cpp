#include "mono_msckf/core/camera/calibration_writer.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

namespace mono_msckf {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

Eigen::Matrix4d cameraToBody(const Extrinsics& e) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = e.q_b_c.toRotationMatrix();
  T.topRightCorner<3, 1>() = e.p_c_in_b;
  return T;
}

Eigen::Matrix4d inverseRigid(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -inv.topLeftCorner<3, 3>() * T.topRightCorner<3, 1>();
  return inv;
}

template <typename V>
std::string list(const V& v) {
  std::ostringstream os;
  os << std::setprecision(12) << "[";
  for (int i = 0; i < static_cast<int>(v.size()); ++i) os << (i ? ", " : "") << v[i];
  os << "]";
  return os.str();
}

// The comment block both formats carry: provenance and the 1-sigma of what was estimated.
std::string header(const EstimatedCalibration& c, const char* frame_note) {
  std::ostringstream os;
  os << std::setprecision(4);
  os << "# Calibration estimated by mono_msckf" << (c.provenance.empty() ? "" : ": " + c.provenance) << "\n";
  if (c.intrinsics_estimated) {
    const Eigen::Matrix<double, 8, 1>& sd = c.intrinsics_std;
    os << "# Intrinsics estimated; 1-sigma: fx fy cx cy " << sd(0) << " " << sd(1) << " " << sd(2) << " " << sd(3)
       << " px";
    if (c.camera.distortion_model != DistortionModel::kNone)
      os << ", distortion " << sd(4) << " " << sd(5) << " " << sd(6) << " " << sd(7);
    os << ".\n";
  } else {
    os << "# Intrinsics and distortion: as configured (fixed, not estimated).\n";
  }
  if (c.extrinsics_estimated) {
    const Eigen::Matrix<double, 6, 1> sd = c.extrinsics_cov.diagonal().cwiseMax(0.0).cwiseSqrt();
    os << "# Extrinsics estimated; 1-sigma: rotation (body frame) " << kRadToDeg * sd(0) << " " << kRadToDeg * sd(1)
       << " " << kRadToDeg * sd(2) << " deg, camera position in the body frame " << 1e3 * sd(3) << " "
       << 1e3 * sd(4) << " " << 1e3 * sd(5) << " mm" << frame_note << ".\n";
  } else {
    os << "# Extrinsics: as configured (fixed, not estimated).\n";
  }
  if (c.timeshift_estimated)
    os << "# Time offset estimated; 1-sigma " << 1e3 * c.timeshift_std_s << " ms (t_imu = t_cam + timeshift).\n";
  else
    os << "# Time offset: as configured (fixed, not estimated).\n";
  return os.str();
}

bool writeFile(const std::string& path, const std::string& text, std::string* error) {
  std::ofstream f(path);
  if (f) f << text;
  if (!f) {
    if (error) *error = "cannot write " + path;
    return false;
  }
  return true;
}

}  // namespace

bool writeKalibrCamchain(const std::string& path, const EstimatedCalibration& c, std::string* error) {
  const CameraCalibration& cam = c.camera;
  const Eigen::Matrix4d T_cam_imu = inverseRigid(cameraToBody(cam.extrinsics));
  std::ostringstream os;
  os << header(c, "") << std::setprecision(12) << "cam0:\n"
     << "  camera_model: " << cam.camera_model << "\n"
     << "  distortion_model: " << toString(cam.distortion_model) << "\n";
  if (cam.distortion_model != DistortionModel::kNone) os << "  distortion_coeffs: " << list(cam.distortion) << "\n";
  os << "  intrinsics: " << list(cam.intrinsics) << "\n"
     << "  resolution: [" << cam.width_px << ", " << cam.height_px << "]\n"
     << "  T_cam_imu:\n";
  for (int r = 0; r < 4; ++r) os << "  - " << list(Eigen::Vector4d(T_cam_imu.row(r).transpose())) << "\n";
  os << "  timeshift_cam_imu: " << c.timeshift_cam_imu_s << "\n";
  return writeFile(path, os.str(), error);
}

bool writeAslCameraYaml(const std::string& path, const EstimatedCalibration& c, std::string* error) {
  const CameraCalibration& cam = c.camera;
  const Eigen::Matrix4d T_BS = cameraToBody(cam.extrinsics);
  Eigen::Matrix<double, 16, 1> data;
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) data(4 * r + k) = T_BS(r, k);
  std::ostringstream os;
  os << header(c, "") << "# The ASL format has no time offset field: timeshift_cam_imu " << std::setprecision(6)
     << 1e3 * c.timeshift_cam_imu_s << " ms goes into camera/timeshift_cam_imu_s of the config.\n"
     << std::setprecision(12) << "sensor_type: camera\n"
     << "comment: estimated by mono_msckf\n"
     << "T_BS:\n  cols: 4\n  rows: 4\n  data: " << list(data) << "\n"
     << "rate_hz: " << cam.rate_hz << "\n"
     << "resolution: [" << cam.width_px << ", " << cam.height_px << "]\n"
     << "camera_model: " << cam.camera_model << "\n"
     << "intrinsics: " << list(cam.intrinsics) << "\n"
     << "distortion_model: "
     << (cam.distortion_model == DistortionModel::kRadTan ? "radial-tangential" : toString(cam.distortion_model)) << "\n"
     << "distortion_coefficients: "
     << (cam.distortion_model == DistortionModel::kNone ? std::string("[]") : list(cam.distortion)) << "\n";
  return writeFile(path, os.str(), error);
}

}  // namespace mono_msckf
