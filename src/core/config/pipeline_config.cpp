#include "mono_msckf/core/config/pipeline_config.h"

#include <sys/stat.h>

#include <cmath>
#include <iomanip>
#include <sstream>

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

// An enum given by name; unknown names are errors that list the valid ones.
template <typename E>
void readEnum(ParamReader* r, const std::string& key, const std::vector<std::pair<std::string, E>>& names, E* out) {
  std::string s;
  if (!r->required(key, &s)) return;
  std::string valid;
  for (const auto& n : names) {
    if (n.first == s) {
      *out = n.second;
      return;
    }
    valid += (valid.empty() ? "" : ", ") + n.first;
  }
  r->fail(key, "must be one of " + valid + ", got '" + s + "'");
}

void readSize(ParamReader* r, const std::string& key, std::size_t* out) {
  int v = static_cast<int>(*out);
  if (!r->required(key, &v)) return;
  if (v < 0) {
    r->fail(key, "must be >= 0");
    return;
  }
  *out = static_cast<std::size_t>(v);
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
  r->optional("camera/camera_model", &c.camera_model);
  readEnum<DistortionModel>(r, "camera/distortion_model", distortionModelNames(), &c.distortion_model);
  std::vector<double> v;
  if (r->requiredList("camera/intrinsics", 4, &v)) c.intrinsics = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
  if (r->requiredList("camera/distortion_coefficients", 4, &v))
    c.distortion = Eigen::Vector4d(v[0], v[1], v[2], v[3]);
  if (r->requiredList("camera/resolution", 2, &v)) {
    if (v[0] != std::floor(v[0]) || v[1] != std::floor(v[1]) || v[0] < 1 || v[1] < 1) {
      r->fail("camera/resolution", "must be two positive integers [width, height]");
    } else {
      c.width_px = static_cast<int>(v[0]);
      c.height_px = static_cast<int>(v[1]);
    }
  }
  r->required("camera/rate_hz", &c.rate_hz);
  r->optional("camera/timeshift_cam_imu_s", &cfg->timeshift_cam_imu_s);
  // Exactly one extrinsic key, so that the direction of the transform is never guessed.
  const bool has_tbs = r->has("camera/T_BS"), has_tci = r->has("camera/T_cam_imu");
  if (has_tbs == has_tci) {
    r->fail(has_tbs ? "camera/T_cam_imu" : "camera/T_BS",
            has_tbs ? "given together with camera/T_BS: give exactly one (T_BS: camera->body, EuRoC; "
                      "T_cam_imu: body->camera, Kalibr)"
                    : "is missing (or give camera/T_cam_imu, Kalibr's body->camera transform)");
  } else {
    const std::string key = has_tbs ? "camera/T_BS" : "camera/T_cam_imu";
    if (r->requiredList(key, 16, &v)) {
      Mat3 R;
      Vec3 t;
      std::string error;
      if (!transformFromRowMajor(v, &R, &t, &error)) {
        r->fail(key, error);
      } else {
        c.extrinsics = has_tbs ? extrinsicsFromTBS(R, t) : extrinsicsFromTCamImu(R, t);
      }
    }
  }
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

void readFrontend(ParamReader* r, FrontendOptions* f) {
  DetectorOptions& d = f->detector;
  r->required("frontend/detector/grid_rows", &d.grid_rows);
  r->required("frontend/detector/grid_cols", &d.grid_cols);
  r->required("frontend/detector/max_features", &d.max_features);
  r->required("frontend/detector/min_features_per_cell", &d.min_features_per_cell);
  r->required("frontend/detector/min_distance_px", &d.min_distance_px);
  r->required("frontend/detector/quality_level", &d.quality_level);
  r->required("frontend/detector/block_size_px", &d.block_size_px);
  r->required("frontend/detector/border_px", &d.border_px);
  r->required("frontend/detector/pyramid_level", &d.pyramid_level);

  KltOptions& k = f->klt;
  r->required("frontend/klt/window_px", &k.window_px);
  r->required("frontend/klt/pyramid_levels", &k.pyramid_levels);
  r->required("frontend/klt/max_iterations", &k.max_iterations);
  r->required("frontend/klt/epsilon_px", &k.epsilon_px);
  r->required("frontend/klt/min_eig_threshold", &k.min_eig_threshold);
  r->required("frontend/klt/forward_backward", &k.forward_backward);
  r->required("frontend/klt/fb_threshold_px", &k.fb_threshold_px);
  r->required("frontend/klt/border_px", &k.border_px);

  RansacOptions& s = f->ransac;
  readEnum<RansacMethod>(r, "frontend/ransac/method",
                         {{"none", RansacMethod::kNone},
                          {"two_point", RansacMethod::kTwoPoint},
                          {"essential", RansacMethod::kEssential}},
                         &s.method);
  r->required("frontend/ransac/threshold_px", &s.threshold_px);
  r->required("frontend/ransac/confidence", &s.confidence);
  r->required("frontend/ransac/max_iterations", &s.max_iterations);
  r->required("frontend/ransac/static_displacement_px", &s.static_displacement_px);
  r->required("frontend/ransac/min_pairs", &s.min_pairs);
  int seed = static_cast<int>(s.seed);
  if (r->required("frontend/ransac/seed", &seed)) {
    if (seed < 0) r->fail("frontend/ransac/seed", "must be >= 0");
    s.seed = static_cast<std::uint32_t>(seed);
  }

  OrbGateOptions& g = f->orb_gate;
  r->required("frontend/orb_gate/enabled", &g.enabled);
  readEnum<OrbOrientation>(r, "frontend/orb_gate/orientation",
                           {{"none", OrbOrientation::kNone},
                            {"intensity_centroid", OrbOrientation::kIntensityCentroid},
                            {"gyro", OrbOrientation::kGyro}},
                           &g.orientation);
  r->required("frontend/orb_gate/matched_peak", &g.matched_peak);
  r->required("frontend/orb_gate/matched_sigma", &g.matched_sigma);
  r->required("frontend/orb_gate/unmatched_peak", &g.unmatched_peak);
  r->required("frontend/orb_gate/unmatched_sigma", &g.unmatched_sigma);
  r->required("frontend/orb_gate/box_px", &g.box_px);

  readEnum<FrontendOptions::Equalization>(r, "frontend/equalization",
                                          {{"none", FrontendOptions::Equalization::kNone},
                                           {"histogram", FrontendOptions::Equalization::kHistogram},
                                           {"clahe", FrontendOptions::Equalization::kClahe}},
                                          &f->equalization);
  r->required("frontend/clahe_clip_limit", &f->clahe_clip_limit);
  r->required("frontend/use_gyro_prediction", &f->use_gyro_prediction);
  r->required("frontend/max_rotation_rad", &f->max_rotation_rad);
  r->required("frontend/max_frame_gap_s", &f->max_frame_gap_s);
  r->required("frontend/max_gyro_extrapolation_s", &f->max_gyro_extrapolation_s);
  r->required("frontend/min_mean_intensity", &f->min_mean_intensity);
  r->required("frontend/max_mean_intensity", &f->max_mean_intensity);
  r->required("frontend/min_std_intensity", &f->min_std_intensity);
}

void readEstimator(ParamReader* r, EstimatorOptions* e) {
  double g = -e->propagator.gravity_in_w.z();
  if (r->required("estimator/gravity_m_s2", &g)) e->propagator.gravity_in_w = Vec3(0.0, 0.0, -g);
  readEnum<TransitionModel>(r, "estimator/transition_model",
                            {{"closed_form", TransitionModel::kClosedForm},
                             {"paper_eq69", TransitionModel::kPaperEq69},
                             {"first_order", TransitionModel::kFirstOrder}},
                            &e->propagator.model);
  r->required("estimator/imu_warn_dt_s", &e->propagator.warn_dt_s);
  r->required("estimator/imu_max_dt_s", &e->propagator.max_dt_s);
  r->required("estimator/imu_gap_gyro_std_rad_s", &e->propagator.gap_gyro_std_rad_s);
  r->required("estimator/imu_gap_accel_std_m_s2", &e->propagator.gap_accel_std_m_s2);
  readSize(r, "estimator/imu_buffer_capacity", &e->imu_buffer_capacity);
  r->required("estimator/max_abs_gyro_rad_s", &e->max_abs_gyro_rad_s);
  r->required("estimator/max_abs_accel_m_s2", &e->max_abs_accel_m_s2);

  r->required("estimator/estimate_extrinsics", &e->estimate_extrinsics);
  r->required("estimator/extrinsic_rot_std_rad", &e->extrinsic_rot_std_rad);
  r->required("estimator/extrinsic_pos_std_m", &e->extrinsic_pos_std_m);
  r->required("estimator/estimate_intrinsics", &e->estimate_intrinsics);
  r->required("estimator/intrinsics_focal_std_px", &e->intrinsics_focal_std_px);
  r->required("estimator/intrinsics_center_std_px", &e->intrinsics_center_std_px);
  r->required("estimator/intrinsics_radial_std", &e->intrinsics_radial_std);
  r->required("estimator/intrinsics_tangential_std", &e->intrinsics_tangential_std);
  r->required("estimator/max_focal_change", &e->max_focal_change);
  r->required("estimator/estimate_time_offset", &e->estimate_time_offset);
  r->required("estimator/time_offset_std_s", &e->time_offset_std_s);
  r->required("estimator/max_time_offset_s", &e->max_time_offset_s);

  r->required("estimator/pixel_noise_std_px", &e->pixel_noise_std_px);
  r->required("estimator/chi2_multiplier", &e->chi2_multiplier);
  r->required("estimator/use_fej", &e->use_fej);

  r->required("estimator/max_clones", &e->max_clones);
  r->required("estimator/max_track_length", &e->max_track_length);
  r->required("estimator/min_track_length", &e->min_track_length);
  readEnum<PruningPolicy>(r, "estimator/pruning",
                          {{"oldest", PruningPolicy::kOldest}, {"keyframe", PruningPolicy::kKeyframe}}, &e->pruning);
  r->required("estimator/keyframe_min_translation_m", &e->keyframe_min_translation_m);
  r->required("estimator/keyframe_min_rotation_rad", &e->keyframe_min_rotation_rad);
  readSize(r, "estimator/max_map_features", &e->max_map_features);
  r->required("estimator/max_features_per_update", &e->max_features_per_update);
  r->required("estimator/max_tracked_features_per_update", &e->max_tracked_features_per_update);
  r->required("estimator/max_slam_features", &e->max_slam_features);
  r->required("estimator/slam_max_relative_std", &e->slam_max_relative_std);
  r->required("estimator/slam_point_drift_px", &e->slam_point_drift_px);

  r->required("estimator/min_parallax_rad", &e->min_parallax_rad);
  r->required("estimator/min_depth_m", &e->min_depth_m);
  r->required("estimator/max_depth_m", &e->max_depth_m);
  r->required("estimator/max_reprojection_px", &e->max_reprojection_px);
  r->required("estimator/triangulation_max_iterations", &e->triangulation_max_iterations);

  r->required("estimator/still_max_displacement_px", &e->still_max_displacement_px);
  r->required("estimator/still_displacement_quantile", &e->still_displacement_quantile);
  r->required("estimator/still_min_frames", &e->still_min_frames);
  r->required("estimator/still_min_tracked_features", &e->still_min_tracked_features);
  r->required("estimator/still_max_imu_gap_s", &e->still_max_imu_gap_s);
  r->required("estimator/still_max_window_s", &e->still_max_window_s);
  r->required("estimator/still_max_accel_std_m_s2", &e->still_max_accel_std_m_s2);
  r->required("estimator/still_max_gyro_std_rad_s", &e->still_max_gyro_std_rad_s);
  r->required("estimator/init_roll_pitch_std_rad", &e->init_roll_pitch_std_rad);
  r->required("estimator/init_yaw_std_rad", &e->init_yaw_std_rad);
  r->required("estimator/init_pos_std_m", &e->init_pos_std_m);
  r->required("estimator/init_vel_std_m_s", &e->init_vel_std_m_s);
  r->required("estimator/init_bg_std_rad_s", &e->init_bg_std_rad_s);
  r->required("estimator/init_ba_std_m_s2", &e->init_ba_std_m_s2);
  r->required("estimator/waiting_log_period_s", &e->waiting_log_period_s);

  r->required("estimator/zupt_enabled", &e->zupt.enabled);
  r->required("estimator/zupt_max_displacement_px", &e->zupt.max_displacement_px);
  r->required("estimator/zupt_min_tracked_features", &e->zupt.min_tracked_features);
  r->required("estimator/zupt_velocity_std_m_s", &e->zupt.velocity_std_m_s);
  r->required("estimator/zupt_chi2_multiplier", &e->zupt.chi2_multiplier);
  r->required("estimator/zupt_persist_frames", &e->zupt.persist_frames);

  readSize(r, "estimator/max_pending_frames", &e->max_pending_frames);
  r->required("estimator/max_frame_imu_wait_s", &e->max_frame_imu_wait_s);

  r->required("estimator/max_speed_m_s", &e->max_speed_m_s);
  r->required("estimator/max_gyro_bias_rad_s", &e->max_gyro_bias_rad_s);
  r->required("estimator/max_accel_bias_m_s2", &e->max_accel_bias_m_s2);
  r->required("estimator/psd_check_period_frames", &e->psd_check_period_frames);

  HealthMonitorOptions& h = e->health_monitor;
  r->required("estimator/health_monitor_enabled", &h.enabled);
  r->required("estimator/health_window_s", &h.window_s);
  r->required("estimator/health_min_gate_features", &h.min_gate_features);
  r->required("estimator/health_max_gate_reject_fraction", &h.max_gate_reject_fraction);
  r->required("estimator/health_max_nis_per_dof", &h.max_nis_per_dof);
  r->required("estimator/health_pos_growth_window_s", &h.pos_growth_window_s);
  r->required("estimator/health_max_pos_std_growth_m_s", &h.max_pos_std_growth_m_s);
  r->required("estimator/health_release_fraction", &h.release_fraction);
  r->required("estimator/health_diverged_after_s", &h.diverged_after_s);

  readEnum<InitMode>(r, "estimator/init_mode",
                     {{"auto", InitMode::kAuto}, {"static", InitMode::kStatic}, {"dynamic", InitMode::kDynamic}},
                     &e->init_mode);
  DynamicInitOptions& d = e->dynamic_init;
  r->required("estimator/dynamic_window_s", &d.window_duration_s);
  r->required("estimator/dynamic_min_window_s", &d.min_window_s);
  r->required("estimator/dynamic_min_parallax_deg", &d.min_parallax_deg);
  r->required("estimator/dynamic_min_tracks", &d.min_tracks);
  r->required("estimator/dynamic_max_scale_rel_std", &d.max_scale_rel_std);
  r->required("estimator/dynamic_max_reproj_rms_px", &d.max_reproj_rms_px);
  r->required("estimator/dynamic_retry_s", &e->dynamic_retry_s);
  r->required("estimator/dynamic_keep_window", &d.keep_window);
  r->required("estimator/dynamic_max_window_s", &d.max_window_s);
}

}  // namespace

void readPipelineConfig(ParamReader* reader, const std::string& base_dir, PipelineConfig* out) {
  readCamera(reader, base_dir, out);
  readImu(reader, out);
  readFrontend(reader, &out->frontend);
  readEstimator(reader, &out->estimator);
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
  add("camera (" + camera_source + ")", camera.validate());
  if (!std::isfinite(timeshift_cam_imu_s) || std::fabs(timeshift_cam_imu_s) > 1.0)
    add("camera", "timeshift_cam_imu_s must be within +-1 s");
  if (!(imu_rate_hz > 0.0) || !std::isfinite(imu_rate_hz)) add("imu", "rate_hz must be > 0");
  add("imu (" + imu_source + ")", estimator.propagator.noise.validate());
  add("frontend", frontend.validate());
  add("estimator", estimator.validate());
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

bool loadPipelineConfigFile(const std::string& path, PipelineConfig* out, std::string* errors) {
  YamlParamSource src;
  if (!YamlParamSource::fromFile(path, &src, errors)) return false;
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
