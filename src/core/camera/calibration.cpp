#include "mono_msckf/core/camera/calibration.h"

#include <cmath>
#include <iomanip>

#include "mono_msckf/core/camera/yaml_document.h"
#include "mono_msckf/core/config/yaml_param_source.h"

namespace mono_msckf {

namespace {

bool fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}

std::string knownDistortionModels() {
  std::string names;
  for (const auto& n : distortionModelNames()) names += (names.empty() ? "" : ", ") + n.first;
  return names;
}

void readExtrinsics(ParamReader* r, const std::string& prefix, const CameraLayout& layout, CameraCalibration* c) {
  auto key = [&prefix](const std::string& k) { return prefix.empty() ? k : prefix + "/" + k; };
  std::vector<std::string> given;
  for (const auto& k : layout.extrinsic_keys)
    if (r->has(key(k))) given.push_back(k);
  const bool both_allowed = layout.extrinsic_keys.size() > 1;
  if (given.size() > 1) {
    r->fail(key("T_cam_imu"), "given together with " + key("T_BS") +
                                  ": give exactly one (T_BS: camera->body, EuRoC; T_cam_imu: body->camera, Kalibr)");
    return;
  }
  if (given.empty()) {
    const std::string& first = layout.extrinsic_keys.front();
    r->fail(key(first), both_allowed ? "is missing (or give " + key("T_cam_imu") + ", Kalibr's body->camera transform)"
                                     : "is missing (the camera-IMU transform)");
    return;
  }
  const std::string k = key(given.front());
  std::vector<double> v;
  if (!r->requiredList(k, 16, &v)) return;
  Mat3 R;
  Vec3 t;
  std::string error;
  if (!transformFromRowMajor(v, &R, &t, &error)) {
    r->fail(k, error);
    return;
  }
  c->extrinsics = given.front() == "T_BS" ? extrinsicsFromTBS(R, t) : extrinsicsFromTCamImu(R, t);
}

}  // namespace

const std::vector<std::pair<std::string, DistortionModel>>& distortionModelNames() {
  static const std::vector<std::pair<std::string, DistortionModel>> names = {
      {"radtan", DistortionModel::kRadTan},          {"radial-tangential", DistortionModel::kRadTan},
      {"plumb_bob", DistortionModel::kRadTan},       {"equidistant", DistortionModel::kEquidistant},
      {"fisheye", DistortionModel::kEquidistant},    {"none", DistortionModel::kNone}};
  return names;
}

bool parseDistortionModel(const std::string& name, DistortionModel* model) {
  for (const auto& n : distortionModelNames()) {
    if (n.first == name) {
      *model = n.second;
      return true;
    }
  }
  return false;
}

Extrinsics extrinsicsFromTBS(const Mat3& R_b_c, const Vec3& p_c_in_b) {
  Extrinsics e;
  e.q_b_c = Quaternion::fromRotationMatrix(R_b_c).canonical();
  e.p_c_in_b = p_c_in_b;
  return e;
}

Extrinsics extrinsicsFromTCamImu(const Mat3& R_c_b, const Vec3& p_b_in_c) {
  const Mat3 R_b_c = R_c_b.transpose();
  return extrinsicsFromTBS(R_b_c, -R_b_c * p_b_in_c);
}

bool transformFromRowMajor(const std::vector<double>& T, Mat3* R, Vec3* t, std::string* error) {
  if (T.size() != 16) return fail(error, "transform needs 16 numbers, has " + std::to_string(T.size()));
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = T[4 * i + j];
  const Vec3 tr(T[3], T[7], T[11]);
  if (!r.allFinite() || !tr.allFinite()) return fail(error, "transform is not finite");
  if (std::abs(T[12]) > 1e-9 || std::abs(T[13]) > 1e-9 || std::abs(T[14]) > 1e-9 || std::abs(T[15] - 1.0) > 1e-9)
    return fail(error, "transform's last row is not [0 0 0 1]");
  const double ortho = (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (ortho > 1e-3) return fail(error, "transform's rotation is not orthonormal (|R^T R - I| = " + std::to_string(ortho) + ")");
  if (r.determinant() < 0.0) return fail(error, "transform's rotation is a reflection (det < 0)");
  *R = normalizeRotation(r);
  *t = tr;
  return true;
}

std::string CameraCalibration::validate() const {
  if (camera_model != "pinhole") return "camera_model: only pinhole is supported";
  const std::string cam = cameraModel().validate();
  if (!cam.empty()) return cam;
  if (!(rate_hz >= 0.0) || !std::isfinite(rate_hz)) return "rate_hz: must be >= 0";
  if (!extrinsics.q_b_c.allFinite() || std::abs(extrinsics.q_b_c.norm() - 1.0) > 1e-6)
    return "extrinsics.q_b_c: not a unit quaternion";
  if (!extrinsics.p_c_in_b.allFinite()) return "extrinsics.p_c_in_b: not finite";
  return std::string();
}

void CameraCalibration::print(std::ostream& os) const {
  const Quaternion& q = extrinsics.q_b_c;
  os << std::setprecision(9) << "camera: " << camera_model << " " << toString(distortion_model) << " "
     << width_px << "x" << height_px << " @ " << rate_hz << " Hz\n"
     << "  intrinsics [fx fy cx cy] px: " << intrinsics.transpose() << "\n"
     << "  distortion: " << distortion.transpose() << "\n"
     << "  q_b_c [w x y z]: " << q.w() << " " << q.x() << " " << q.y() << " " << q.z() << "\n"
     << "  p_c_in_b m: " << extrinsics.p_c_in_b.transpose() << "\n";
}

CameraLayout eurocCameraLayout() { return CameraLayout(); }

CameraLayout kalibrCameraLayout() {
  CameraLayout l;
  l.distortion_key = "distortion_coeffs";
  l.extrinsic_keys = {"T_cam_imu"};
  return l;
}

CameraLayout configCameraLayout() {
  CameraLayout l;
  l.extrinsic_keys = {"T_BS", "T_cam_imu"};
  l.camera_model_required = false;
  l.rate_required = true;
  return l;
}

void readCameraCalibration(ParamReader* r, const std::string& prefix, const CameraLayout& layout,
                           CameraCalibration* out) {
  auto key = [&prefix](const std::string& k) { return prefix.empty() ? k : prefix + "/" + k; };
  CameraCalibration c = *out;
  if (layout.camera_model_required ? r->required(key("camera_model"), &c.camera_model)
                                   : r->optional(key("camera_model"), &c.camera_model)) {
    if (c.camera_model != "pinhole")
      r->fail(key("camera_model"), "'" + c.camera_model + "' is not supported (pinhole projection only)");
  }
  std::string model;
  if (r->required(key("distortion_model"), &model) && !parseDistortionModel(model, &c.distortion_model))
    r->fail(key("distortion_model"), "must be one of " + knownDistortionModels() + ", got '" + model + "'");
  std::vector<double> v;
  if (r->requiredList(key("intrinsics"), 4, &v)) c.intrinsics = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
  // Distortion: 4 coefficients; with the model none, none at all (or 4 zeros).
  const std::string dk = key(layout.distortion_key);
  c.distortion.setZero();
  if (c.distortion_model != DistortionModel::kNone) {
    if (r->requiredList(dk, 4, &v)) c.distortion = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
  } else if (r->has(dk) && r->required(dk, &v)) {
    for (double d : v)
      if (d != 0.0) {
        r->fail(dk, "must be empty (or zeros) with distortion_model none");
        break;
      }
  }
  if (r->requiredList(key("resolution"), 2, &v)) {
    if (v[0] != std::floor(v[0]) || v[1] != std::floor(v[1]) || v[0] < 1 || v[1] < 1) {
      r->fail(key("resolution"), "must be two positive integers [width, height]");
    } else {
      c.width_px = static_cast<int>(v[0]);
      c.height_px = static_cast<int>(v[1]);
    }
  }
  if (layout.rate_required || r->has(key("rate_hz")))
    r->required(key("rate_hz"), &c.rate_hz);
  else
    c.rate_hz = 0.0;
  readExtrinsics(r, prefix, layout, &c);
  *out = c;
}

namespace {
// A calibration file through the one reader: false with every problem (file and key named).
bool loadCamera(const std::string& path, const std::string& prefix, const CameraLayout& layout,
                CameraCalibration* out, std::string* error) {
  YamlParamSource src;
  if (!YamlParamSource::fromFile(path, &src, error)) return false;
  if (!prefix.empty() && !src.has(prefix)) return fail(error, path + ": no camera '" + prefix + "'");
  ParamReader r(src);
  CameraCalibration c;
  readCameraCalibration(&r, prefix, layout, &c);
  if (!r.ok()) return fail(error, r.errorText());
  const std::string v = c.validate();
  if (!v.empty()) return fail(error, path + (prefix.empty() ? "" : " " + prefix) + ": " + v);
  *out = c;
  return true;
}
}  // namespace

bool loadEurocCameraYaml(const std::string& path, CameraCalibration* out, std::string* error) {
  return loadCamera(path, "", eurocCameraLayout(), out, error);
}

bool loadKalibrCamchain(const std::string& path, const std::string& camera_name, CameraCalibration* out,
                        std::string* error) {
  return loadCamera(path, camera_name, kalibrCameraLayout(), out, error);
}

bool loadImuNoiseYaml(const std::string& path, ImuNoise* noise, double* rate_hz, std::string* error) {
  YamlNode root;
  if (!loadYamlFile(path, &root, error)) return false;
  const YamlNode* imu = &root;
  if (const YamlNode* sub = root.find("imu0")) imu = sub;
  if (!imu->isMap()) return fail(error, path + ": not a mapping");
  ImuNoise n;
  const std::pair<const char*, double*> fields[] = {
      {"gyroscope_noise_density", &n.gyro_noise_density},
      {"gyroscope_random_walk", &n.gyro_random_walk},
      {"accelerometer_noise_density", &n.accel_noise_density},
      {"accelerometer_random_walk", &n.accel_random_walk}};
  for (const auto& f : fields) {
    const YamlNode* node = imu->find(f.first);
    if (!node) return fail(error, path + ": missing key '" + std::string(f.first) + "'");
    if (!node->asDouble(f.second)) return fail(error, path + ": '" + std::string(f.first) + "' is not a number");
  }
  const std::string v = n.validate();
  if (!v.empty()) return fail(error, path + ": " + v);
  if (rate_hz) {
    *rate_hz = 0.0;
    const YamlNode* rate = imu->find("rate_hz");
    if (!rate) rate = imu->find("update_rate");
    if (rate && !rate->asDouble(rate_hz)) return fail(error, path + ": rate is not a number");
  }
  *noise = n;
  return true;
}

}  // namespace mono_msckf
