#include "mono_msckf/core/config/pipeline_config.h"

#include <sys/stat.h>

#include <cmath>
#include <iomanip>
#include <sstream>

#include "mono_msckf/core/config/override_param_source.h"
#include "mono_msckf/core/config/yaml_param_source.h"
#include "mono_msckf/core/estimator.h"

namespace mono_msckf {
namespace {

bool fileExists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

std::string dirName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? "" : path.substr(0, slash);
}

std::string joinPath(const std::string& dir, const std::string& file) {
  if (file.empty() || file[0] == '/' || dir.empty()) return file;
  return dir + "/" + file;
}

void readCamera(ParamReader* r, const std::string& base_dir, PipelineConfig* cfg) {
  std::string camchain;
  r->optional("camera/kalibr_camchain", &camchain);
  if (!camchain.empty()) {
    const std::string path = joinPath(base_dir, camchain);
    std::string error;
    CameraCalibration cal;
    if (!loadKalibrCamchain(path, "cam0", &cal, &error)) {
      r->fail("camera/kalibr_camchain", "could not be loaded: " + error);
      return;
    }
    // A camchain has no rate; keep the config's when it has one.
    double rate = cal.rate_hz;
    r->optional("camera/rate_hz", &rate);
    cal.rate_hz = rate;
    YamlParamSource chain;
    if (YamlParamSource::fromFile(path, &chain, &error) && chain.has("cam0/timeshift_cam_imu")) {
      ParamReader cr(chain);
      cr.required("cam0/timeshift_cam_imu", &cfg->timeshift_cam_imu_s);
      for (const auto& e : cr.errors()) r->failRaw(e);
    }
    cfg->camera = cal;
    cfg->camera_source = "Kalibr camchain " + path;
    return;
  }
  CameraCalibration c = cfg->camera;
  readCameraCalibration(r, "camera", configCameraLayout(), &c);
  r->optional("camera/timeshift_cam_imu_s", &cfg->timeshift_cam_imu_s);
  cfg->camera = c;
  cfg->camera_source = r->source().describe();
}

void readImu(ParamReader* r, PipelineConfig* cfg) {
  ImuNoise& n = cfg->estimator.propagator.noise;
  r->required("imu/gyroscope_noise_density", &n.gyro_noise_density);
  r->required("imu/gyroscope_random_walk", &n.gyro_random_walk);
  r->required("imu/accelerometer_noise_density", &n.accel_noise_density);
  r->required("imu/accelerometer_random_walk", &n.accel_random_walk);
  r->required("imu/rate_hz", &cfg->imu_rate_hz);
  cfg->imu_source = r->source().describe();
}

}  // namespace

void readPipelineConfig(ParamReader* reader, const std::string& base_dir, PipelineConfig* out) {
  readCamera(reader, base_dir, out);
  readImu(reader, out);
  // All optional: a key left out keeps its documented default (docs/parameters.md).
  frontendOptionList().read(reader, "frontend", &out->frontend);
  estimatorOptionList().read(reader, "estimator", &out->estimator);
}

std::string PipelineConfig::finalizeAndValidate() {
  estimator.extrinsics = camera.extrinsics;
  if (camera.validate().empty()) estimator.camera = camera.cameraModel();
  // The estimator converts pixel figures (noise, thresholds) with one focal length.
  estimator.focal_length_px = 0.5 * (camera.intrinsics[0] + camera.intrinsics[1]);
  std::string out;
  auto add = [&out](const std::string& part, const std::string& msg) {
    if (msg.empty()) return;
    if (!out.empty()) out += "\n";
    out += part + ": " + msg;
  };
  // Option messages start with their key: the full key (estimator/max_clones) is what a user greps.
  auto addAll = [&out](const std::vector<std::string>& msgs) {
    for (const auto& m : msgs) out += (out.empty() ? "" : "\n") + m;
  };
  add("camera (" + camera_source + ")", camera.validate());
  if (!std::isfinite(timeshift_cam_imu_s) || std::fabs(timeshift_cam_imu_s) > 1.0)
    add("camera", "timeshift_cam_imu_s must be within +-1 s");
  if (!(imu_rate_hz > 0.0) || !std::isfinite(imu_rate_hz)) add("imu", "rate_hz must be > 0");
  add("imu (" + imu_source + ")", estimator.propagator.noise.validate());
  addAll(frontendOptionList().errors(frontend, "frontend/"));
  addAll(estimatorOptionList().errors(estimator, "estimator/"));
  return out;
}

void PipelineConfig::print(std::ostream& os) const {
  os << "camera calibration from " << camera_source << ":\n";
  camera.print(os);
  os << "\n  timeshift_cam_imu " << timeshift_cam_imu_s << " s\n";
  const ImuNoise& n = estimator.propagator.noise;
  os << "imu from " << imu_source << ": gyro noise " << n.gyro_noise_density << " rad/s/sqrt(Hz), gyro walk "
     << n.gyro_random_walk << " rad/s^2/sqrt(Hz), accel noise " << n.accel_noise_density
     << " m/s^2/sqrt(Hz), accel walk " << n.accel_random_walk << " m/s^3/sqrt(Hz), rate " << imu_rate_hz << " Hz\n";
  frontend.print(os);
  os << "\n";
  estimator.print(os);
  os << "\n";
}

bool loadPipelineConfigFile(const std::string& path, PipelineConfig* out, std::string* errors,
                            const std::vector<std::string>& overrides) {
  YamlParamSource file;
  if (!YamlParamSource::fromFile(path, &file, errors)) return false;
  OverrideParamSource src(file);
  for (const auto& o : overrides)
    if (!src.set(o, errors)) return false;
  ParamReader reader(src);
  PipelineConfig cfg;
  readPipelineConfig(&reader, dirName(path), &cfg);
  if (!reader.ok()) {
    *errors = reader.errorText();
    return false;
  }
  const std::string v = cfg.finalizeAndValidate();
  if (!v.empty()) {
    *errors = v;
    return false;
  }
  *out = cfg;
  return true;
}

bool applyAslCalibration(const std::string& asl_root, PipelineConfig* cfg, std::string* applied, std::string* error) {
  applied->clear();
  const std::string cam = asl_root + "/mav0/cam0/sensor.yaml";
  const std::string imu = asl_root + "/mav0/imu0/sensor.yaml";
  if (fileExists(cam)) {
    CameraCalibration c;
    if (!loadEurocCameraYaml(cam, &c, error)) return false;
    cfg->camera = c;
    cfg->camera_source = cam;
    cfg->timeshift_cam_imu_s = 0.0;  // EuRoC/ASL timestamps are already synchronized
    *applied += "camera calibration (intrinsics, distortion, resolution, rate, T_BS) from " + cam + "\n";
  }
  if (fileExists(imu)) {
    ImuNoise n;
    double rate = 0.0;
    if (!loadImuNoiseYaml(imu, &n, &rate, error)) return false;
    cfg->estimator.propagator.noise = n;
    if (rate > 0.0) cfg->imu_rate_hz = rate;
    cfg->imu_source = imu;
    *applied += "IMU noise densities and rate from " + imu + "\n";
  }
  const std::string v = cfg->finalizeAndValidate();
  if (!v.empty()) {
    *error = v;
    return false;
  }
  return true;
}

std::unique_ptr<Frontend> makeFrontend(const PipelineConfig& cfg) {
  return std::unique_ptr<Frontend>(new Frontend(cfg.camera.cameraModel(), cfg.camera.extrinsics, cfg.frontend));
}

std::unique_ptr<Estimator> makeEstimator(const PipelineConfig& cfg) {
  return std::unique_ptr<Estimator>(new Estimator(cfg.estimator));
}

EstimatedCalibration estimatedCalibration(const PipelineConfig& cfg, const EstimatorOutput& out,
                                          const std::string& provenance) {
  EstimatedCalibration c;
  c.camera = cfg.camera;
  c.camera.extrinsics = out.extrinsics;
  c.intrinsics_estimated = cfg.estimator.intrinsicsEstimated();
  if (c.intrinsics_estimated) {
    c.camera.intrinsics = out.camera_parameters.head<4>();
    if (c.camera.distortion_model != DistortionModel::kNone) c.camera.distortion = out.camera_parameters.tail<4>();
    c.intrinsics_std = out.camera_parameters_std;
  }
  c.extrinsics_estimated = cfg.estimator.estimate_extrinsics;
  c.extrinsics_cov = out.P_extrinsics;
  c.timeshift_cam_imu_s = cfg.timeshift_cam_imu_s + out.time_offset_s;
  c.timeshift_estimated = cfg.estimator.estimate_time_offset;
  c.timeshift_std_s = out.time_offset_std_s;
  c.provenance = provenance;
  return c;
}

bool writeEstimatedCalibration(const std::string& dir, const PipelineConfig& cfg, const EstimatorOutput& out,
                               const std::string& provenance, std::string* summary, std::string* error) {
  const EstimatedCalibration c = estimatedCalibration(cfg, out, provenance);
  const std::string chain = joinPath(dir, "calibration_camchain.yaml"), asl = joinPath(dir, "calibration_sensor.yaml");
  if (!writeKalibrCamchain(chain, c, error) || !writeAslCameraYaml(asl, c, error)) return false;
  std::ostringstream os;
  os << std::setprecision(3) << chain << ", " << asl << " (extrinsics moved "
     << angleBetween(c.camera.extrinsics.q_b_c, cfg.camera.extrinsics.q_b_c) * 180.0 / M_PI << " deg, "
     << 1e3 * (c.camera.extrinsics.p_c_in_b - cfg.camera.extrinsics.p_c_in_b).norm()
     << " mm from the configured ones; ";
  if (c.intrinsics_estimated) {
    const Eigen::Vector4d& k0 = cfg.camera.intrinsics;
    const Eigen::Vector4d& k = c.camera.intrinsics;
    os << "intrinsics moved fx " << 100.0 * (k[0] / k0[0] - 1.0) << " %, fy " << 100.0 * (k[1] / k0[1] - 1.0)
       << " %, principal point (" << k[2] - k0[2] << ", " << k[3] - k0[3] << ") px; ";
  }
  os << "timeshift_cam_imu " << 1e3 * c.timeshift_cam_imu_s << " ms)";
  if (summary) *summary = os.str();
  return true;
}

}  // namespace mono_msckf
