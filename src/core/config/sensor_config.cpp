#include "mono_msckf/core/config/sensor_config.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include <Eigen/SVD>

#include "mono_msckf/core/config/yaml_param_source.h"

namespace mono_msckf {
namespace {

Eigen::Matrix4d rowMajor4x4(const std::vector<double>& v) {
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
  return T;
}

// Returns an error text if T is not a rigid transform within calibration-file precision.
std::string checkRigid(const Eigen::Matrix4d& T) {
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-3) return "is not a rotation (|R^T R - I| = " + std::to_string(orth) + ")";
  if (R.determinant() < 0.0) return "has a reflection (det R < 0)";
  if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) return "last row must be [0, 0, 0, 1]";
  return "";
}

std::string normalizeDistortion(const std::string& m) {
  if (m == "radtan" || m == "radial-tangential" || m == "plumb_bob") return "radtan";
  if (m == "equidistant" || m == "fisheye" || m == "equi") return "equidistant";
  if (m == "none") return "none";
  return m;  // rejected by validate()
}

}  // namespace

Eigen::Matrix4d cleanRigidTransform(const Eigen::Matrix4d& T) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0.0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1.0;
    R = U * svd.matrixV().transpose();
  }
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  out.topLeftCorner<3, 3>() = R;
  out.topRightCorner<3, 1>() = T.topRightCorner<3, 1>();
  return out;
}

Eigen::Matrix4d invertRigidTransform(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d Rt = T.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = Rt;
  inv.topRightCorner<3, 1>() = -Rt * T.topRightCorner<3, 1>();
  return inv;
}

std::string CameraCalibrationParams::validate() const {
  if (camera_model != "pinhole") return "camera_model must be 'pinhole', got '" + camera_model + "'";
  if (distortion_model != "radtan" && distortion_model != "equidistant" && distortion_model != "none")
    return "distortion_model must be radtan (radial-tangential), equidistant or none, got '" + distortion_model + "'";
  if (!(fu > 0.0 && fv > 0.0 && std::isfinite(fu) && std::isfinite(fv))) return "intrinsics: fu, fv must be > 0";
  if (!(std::isfinite(cu) && std::isfinite(cv))) return "intrinsics: cu, cv must be finite";
  if (width <= 0 || height <= 0) return "resolution must be two positive integers [width, height]";
  if (cu < 0.0 || cu > width || cv < 0.0 || cv > height) return "intrinsics: principal point outside the image";
  const std::size_t want = distortion_model == "none" ? 0u : 4u;
  if (distortion.size() != want && !(distortion_model == "radtan" && distortion.size() == 5))
    return "distortion_coefficients must have " + std::to_string(want) + " values for " + distortion_model;
  for (double d : distortion)
    if (!std::isfinite(d)) return "distortion_coefficients must be finite";
  if (!(rate_hz >= 0.0 && std::isfinite(rate_hz))) return "rate_hz must be >= 0";
  if (!std::isfinite(timeshift_cam_imu_s) || std::fabs(timeshift_cam_imu_s) > 1.0)
    return "timeshift_cam_imu_s must be within +-1 s";
  const std::string rigid = checkRigid(T_B_C);
  if (!rigid.empty()) return "T_BS / T_cam_imu " + rigid;
  return "";
}

std::string CameraCalibrationParams::print() const {
  std::ostringstream os;
  os << std::setprecision(9);
  os << "camera (" << source << "): " << camera_model << "/" << distortion_model << " " << width << "x" << height
     << " fu=" << fu << " fv=" << fv << " cu=" << cu << " cv=" << cv << " dist=[";
  for (std::size_t i = 0; i < distortion.size(); ++i) os << (i ? ", " : "") << distortion[i];
  os << "] rate=" << rate_hz << " Hz timeshift=" << timeshift_cam_imu_s << " s\n  T_BS (camera->body) =";
  for (int r = 0; r < 3; ++r) {
    os << " [";
    for (int c = 0; c < 4; ++c) os << (c ? ", " : "") << T_B_C(r, c);
    os << "]";
  }
  return os.str();
}

std::string ImuCalibrationParams::print() const {
  std::ostringstream os;
  os << "imu (" << source << "): gyro noise " << noise.gyro_noise_density << " rad/s/sqrt(Hz), gyro walk "
     << noise.gyro_random_walk << " rad/s^2/sqrt(Hz), accel noise " << noise.accel_noise_density
     << " m/s^2/sqrt(Hz), accel walk " << noise.accel_random_walk << " m/s^3/sqrt(Hz), rate " << rate_hz << " Hz";
  return os.str();
}

void readCameraCalibration(ParamReader* reader, const std::string& prefix, CameraCalibrationParams* out) {
  const std::string p = prefix.empty() ? "" : prefix + "/";
  CameraCalibrationParams c = *out;
  reader->optional(p + "camera_model", &c.camera_model);
  std::string dist_model = c.distortion_model;
  reader->required(p + "distortion_model", &dist_model);
  c.distortion_model = normalizeDistortion(dist_model);
  std::vector<double> k;
  if (reader->requiredList(p + "intrinsics", 4, &k)) {
    c.fu = k[0];
    c.fv = k[1];
    c.cu = k[2];
    c.cv = k[3];
  }
  // Kalibr spells it distortion_coeffs, EuRoC distortion_coefficients: take either, not both.
  const bool has_euroc = reader->has(p + "distortion_coefficients");
  const bool has_kalibr = reader->has(p + "distortion_coeffs");
  if (has_euroc && has_kalibr) {
    reader->fail(p + "distortion_coeffs", "given together with distortion_coefficients: keep one");
  } else if (c.distortion_model == "none" && !has_euroc && !has_kalibr) {
    c.distortion.clear();
  } else {
    reader->required(p + (has_kalibr ? "distortion_coeffs" : "distortion_coefficients"), &c.distortion);
  }
  std::vector<double> res;
  if (reader->requiredList(p + "resolution", 2, &res)) {
    if (res[0] != std::floor(res[0]) || res[1] != std::floor(res[1]))
      reader->fail(p + "resolution", "must be integers [width, height]");
    c.width = static_cast<int>(res[0]);
    c.height = static_cast<int>(res[1]);
  }
  reader->optional(p + "rate_hz", &c.rate_hz);
  reader->optional(p + "timeshift_cam_imu_s", &c.timeshift_cam_imu_s);
  const bool has_tbs = reader->has(p + "T_BS");
  const bool has_tci = reader->has(p + "T_cam_imu");
  std::vector<double> m;
  if (has_tbs && has_tci) {
    reader->fail(p + "T_cam_imu", "given together with T_BS: give exactly one (T_BS camera->body, EuRoC; "
                                  "T_cam_imu body->camera, Kalibr)");
  } else if (!has_tbs && !has_tci) {
    reader->fail(p + "T_BS", "is missing (or give T_cam_imu, Kalibr's body->camera transform)");
  } else if (reader->requiredList(p + (has_tbs ? "T_BS" : "T_cam_imu"), 16, &m)) {
    const Eigen::Matrix4d T = rowMajor4x4(m);
    const std::string rigid = checkRigid(T);
    if (!rigid.empty()) {
      reader->fail(p + (has_tbs ? "T_BS" : "T_cam_imu"), rigid);
    } else {
      c.T_B_C = has_tbs ? cleanRigidTransform(T) : invertRigidTransform(cleanRigidTransform(T));
    }
  }
  if (c.source.empty()) c.source = reader->source().describe();
  if (reader->ok()) {
    const std::string v = c.validate();
    if (!v.empty()) reader->fail(p + "*", v);
  }
  *out = c;
}

void readImuCalibration(ParamReader* reader, const std::string& prefix, ImuCalibrationParams* out) {
  const std::string p = prefix.empty() ? "" : prefix + "/";
  ImuCalibrationParams c = *out;
  reader->required(p + "gyroscope_noise_density", &c.noise.gyro_noise_density);
  reader->required(p + "gyroscope_random_walk", &c.noise.gyro_random_walk);
  reader->required(p + "accelerometer_noise_density", &c.noise.accel_noise_density);
  reader->required(p + "accelerometer_random_walk", &c.noise.accel_random_walk);
  reader->optional(p + "rate_hz", &c.rate_hz);
  if (!(c.rate_hz > 0.0)) reader->fail(p + "rate_hz", "must be > 0 Hz");
  const std::string v = c.noise.validate();
  if (!v.empty()) reader->fail(p + "*", v);
  if (c.source.empty()) c.source = reader->source().describe();
  *out = c;
}

bool loadKalibrCamchain(const std::string& path, const std::string& cam, CameraCalibrationParams* out,
                        std::string* error) {
  YamlParamSource src(YamlNode(), "");
  if (!YamlParamSource::fromFile(path, &src, error)) return false;
  ParamReader reader(src);
  CameraCalibrationParams c;
  c.source = "Kalibr camchain " + path;
  if (src.has(cam + "/timeshift_cam_imu")) reader.required(cam + "/timeshift_cam_imu", &c.timeshift_cam_imu_s);
  readCameraCalibration(&reader, cam, &c);
  if (!reader.ok()) {
    *error = reader.errorText();
    return false;
  }
  *out = c;
  return true;
}

bool loadEurocCameraYaml(const std::string& path, CameraCalibrationParams* out, std::string* error) {
  YamlParamSource src(YamlNode(), "");
  if (!YamlParamSource::fromFile(path, &src, error)) return false;
  ParamReader reader(src);
  CameraCalibrationParams c;
  c.source = path;
  readCameraCalibration(&reader, "", &c);
  if (!reader.ok()) {
    *error = reader.errorText();
    return false;
  }
  *out = c;
  return true;
}

bool loadEurocImuYaml(const std::string& path, ImuCalibrationParams* out, std::string* error) {
  YamlParamSource src(YamlNode(), "");
  if (!YamlParamSource::fromFile(path, &src, error)) return false;
  ParamReader reader(src);
  ImuCalibrationParams c;
  c.source = path;
  readImuCalibration(&reader, "", &c);
  if (!reader.ok()) {
    *error = reader.errorText();
    return false;
  }
  *out = c;
  return true;
}

}  // namespace mono_msckf
