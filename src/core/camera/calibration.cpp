#include "mono_msckf/core/camera/calibration.h"

#include <cmath>
#include <iomanip>

#include "mono_msckf/core/camera/yaml_document.h"

namespace mono_msckf {

namespace {

bool fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}

bool readVector(const YamlNode& map, const std::string& key, std::size_t n, std::vector<double>* out,
                const std::string& where, std::string* error) {
  const YamlNode* node = map.find(key);
  if (!node) return fail(error, where + ": missing key '" + key + "'");
  if (!node->asFlatDoubles(out)) return fail(error, where + ": '" + key + "' is not a list of numbers");
  if (n > 0 && out->size() != n)
    return fail(error, where + ": '" + key + "' has " + std::to_string(out->size()) + " numbers, expected " +
                           std::to_string(n));
  return true;
}

bool readString(const YamlNode& map, const std::string& key, std::string* out, const std::string& where,
                std::string* error) {
  const YamlNode* node = map.find(key);
  if (!node || !node->isScalar()) return fail(error, where + ": missing key '" + key + "'");
  *out = node->scalar();
  return true;
}

std::string knownDistortionModels() {
  std::string names;
  for (const auto& n : distortionModelNames()) names += (names.empty() ? "" : ", ") + n.first;
  return names;
}

// Fields common to both camera formats.
bool readCameraBody(const YamlNode& cam, const std::string& where, const std::string& distortion_key,
                    CameraCalibration* c, std::string* error) {
  std::string model;
  if (!readString(cam, "camera_model", &model, where, error)) return false;
  if (model != "pinhole") return fail(error, where + ": camera_model '" + model + "' not supported (pinhole only)");
  c->camera_model = model;
  std::vector<double> v;
  if (!readVector(cam, "intrinsics", 4, &v, where, error)) return false;
  c->intrinsics = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
  std::string dist_name;
  if (!readString(cam, "distortion_model", &dist_name, where, error)) return false;
  if (!parseDistortionModel(dist_name, &c->distortion_model))
    return fail(error, where + ": distortion_model '" + dist_name + "' not supported (" + knownDistortionModels() + ")");
  c->distortion.setZero();
  if (c->distortion_model != DistortionModel::kNone || cam.find(distortion_key)) {
    if (!readVector(cam, distortion_key, 0, &v, where, error)) return false;
    if (c->distortion_model == DistortionModel::kNone && !v.empty())
      return fail(error, where + ": distortion_model none with coefficients");
    if (c->distortion_model != DistortionModel::kNone && v.size() != 4)
      return fail(error, where + ": '" + distortion_key + "' needs 4 coefficients, has " + std::to_string(v.size()));
    for (std::size_t i = 0; i < v.size(); ++i) c->distortion[static_cast<int>(i)] = v[i];
  }
  if (!readVector(cam, "resolution", 2, &v, where, error)) return false;
  c->width_px = static_cast<int>(v[0]);
  c->height_px = static_cast<int>(v[1]);
  if (c->width_px != v[0] || c->height_px != v[1]) return fail(error, where + ": resolution must be integers");
  return true;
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

bool loadEurocCameraYaml(const std::string& path, CameraCalibration* out, std::string* error) {
  YamlNode root;
  if (!loadYamlFile(path, &root, error)) return false;
  const std::string where = path;
  if (!root.isMap()) return fail(error, where + ": not a mapping");
  CameraCalibration c;
  if (!readCameraBody(root, where, "distortion_coefficients", &c, error)) return false;
  const YamlNode* tbs = root.find("T_BS");
  if (!tbs || !tbs->isMap()) return fail(error, where + ": missing key 'T_BS' (camera -> body transform)");
  int rows = 0, cols = 0;
  const YamlNode* nr = tbs->find("rows");
  const YamlNode* nc = tbs->find("cols");
  if (!nr || !nc || !nr->asInt(&rows) || !nc->asInt(&cols) || rows != 4 || cols != 4)
    return fail(error, where + ": T_BS must have rows: 4 and cols: 4");
  std::vector<double> data;
  if (!readVector(*tbs, "data", 16, &data, where + " T_BS", error)) return false;
  Mat3 R_b_c;
  Vec3 p_c_in_b;
  std::string terr;
  if (!transformFromRowMajor(data, &R_b_c, &p_c_in_b, &terr)) return fail(error, where + ": T_BS: " + terr);
  c.extrinsics = extrinsicsFromTBS(R_b_c, p_c_in_b);
  c.rate_hz = 0.0;
  if (const YamlNode* rate = root.find("rate_hz")) {
    if (!rate->asDouble(&c.rate_hz)) return fail(error, where + ": rate_hz is not a number");
  }
  const std::string v = c.validate();
  if (!v.empty()) return fail(error, where + ": " + v);
  *out = c;
  return true;
}

bool loadKalibrCamchain(const std::string& path, const std::string& camera_name, CameraCalibration* out,
                        std::string* error) {
  YamlNode root;
  if (!loadYamlFile(path, &root, error)) return false;
  const YamlNode* cam = root.find(camera_name);
  if (!cam || !cam->isMap()) return fail(error, path + ": no camera '" + camera_name + "'");
  const std::string where = path + " " + camera_name;
  CameraCalibration c;
  if (!readCameraBody(*cam, where, "distortion_coeffs", &c, error)) return false;
  std::vector<double> data;
  if (!readVector(*cam, "T_cam_imu", 16, &data, where, error)) return false;
  Mat3 R_c_b;
  Vec3 p_b_in_c;
  std::string terr;
  if (!transformFromRowMajor(data, &R_c_b, &p_b_in_c, &terr)) return fail(error, where + ": T_cam_imu: " + terr);
  c.extrinsics = extrinsicsFromTCamImu(R_c_b, p_b_in_c);
  c.rate_hz = 0.0;
  const std::string v = c.validate();
  if (!v.empty()) return fail(error, where + ": " + v);
  *out = c;
  return true;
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
