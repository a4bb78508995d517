#include "mono_msckf/core/estimator_options.h"

#include <cmath>

namespace mono_msckf {

const char* toString(PruningPolicy p) {
  switch (p) {
    case PruningPolicy::kOldest: return "oldest";
    case PruningPolicy::kKeyframe: return "keyframe";
  }
  return "unknown";
}

const char* toString(InitMode m) {
  switch (m) {
    case InitMode::kAuto: return "auto";
    case InitMode::kStatic: return "static";
    case InitMode::kDynamic: return "dynamic";
  }
  return "unknown";
}

namespace {
bool pos(double v) { return std::isfinite(v) && v > 0.0; }
}  // namespace

std::string EstimatorOptions::validate() const {
  const std::string prop = propagator.validate();
  if (!prop.empty()) return "propagator: " + prop;
  if (imu_buffer_capacity < 10) return "imu_buffer_capacity must be >= 10";
  if (!pos(max_abs_gyro_rad_s)) return "max_abs_gyro_rad_s must be > 0";
  if (!pos(max_abs_accel_m_s2)) return "max_abs_accel_m_s2 must be > 0";
  if (!extrinsics.q_b_c.allFinite() || std::fabs(extrinsics.q_b_c.norm() - 1.0) > 1e-6)
    return "extrinsics.q_b_c must be a finite unit quaternion";
  if (!extrinsics.p_c_in_b.allFinite()) return "extrinsics.p_c_in_b must be finite";
  if (!pos(extrinsic_rot_std_rad)) return "extrinsic_rot_std_rad must be > 0";
  if (!pos(extrinsic_pos_std_m)) return "extrinsic_pos_std_m must be > 0";
  if (camera.width() > 0) {
    const std::string cam = camera.validate();
    if (!cam.empty()) return "camera: " + cam;
  }
  if (!pos(intrinsics_focal_std_px)) return "intrinsics_focal_std_px must be > 0";
  if (!pos(intrinsics_center_std_px)) return "intrinsics_center_std_px must be > 0";
  if (!pos(intrinsics_radial_std)) return "intrinsics_radial_std must be > 0";
  if (!pos(intrinsics_tangential_std)) return "intrinsics_tangential_std must be > 0";
  if (!(pos(max_focal_change) && max_focal_change < 1.0)) return "max_focal_change must be in (0, 1)";
  if (!pos(time_offset_std_s)) return "time_offset_std_s must be > 0";
  if (!pos(max_time_offset_s)) return "max_time_offset_s must be > 0";
  if (!pos(focal_length_px)) return "focal_length_px must be > 0";
  if (!pos(pixel_noise_std_px)) return "pixel_noise_std_px must be > 0";
  if (!pos(chi2_multiplier)) return "chi2_multiplier must be > 0";
  if (max_clones < 3) return "max_clones must be >= 3";
  if (min_track_length < 3) return "min_track_length must be >= 3 (2 observations leave 1 row after the nullspace)";
  if (max_track_length < min_track_length + 1) return "max_track_length must be > min_track_length";
  if (max_track_length > max_clones) return "max_track_length must be <= max_clones (else tracks lose observations to pruning)";
  if (!pos(keyframe_min_translation_m)) return "keyframe_min_translation_m must be > 0";
  if (!pos(keyframe_min_rotation_rad)) return "keyframe_min_rotation_rad must be > 0";
  if (max_map_features < 10) return "max_map_features must be >= 10";
  if (max_features_per_update < 1) return "max_features_per_update must be >= 1";
  if (max_tracked_features_per_update < 1) return "max_tracked_features_per_update must be >= 1";
  if (max_slam_features < 0 || max_slam_features > 200) return "max_slam_features must be in [0, 200]";
  if (!pos(slam_max_relative_std)) return "slam_max_relative_std must be > 0";
  if (!(std::isfinite(slam_point_drift_px) && slam_point_drift_px >= 0.0)) return "slam_point_drift_px must be >= 0";
  if (!(std::isfinite(min_parallax_rad) && min_parallax_rad >= 0.0)) return "min_parallax_rad must be >= 0";
  if (!pos(min_depth_m)) return "min_depth_m must be > 0";
  if (!(max_depth_m > min_depth_m)) return "max_depth_m must be > min_depth_m";
  if (!pos(max_reprojection_px)) return "max_reprojection_px must be > 0";
  if (triangulation_max_iterations < 1) return "triangulation_max_iterations must be >= 1";
  if (!pos(still_max_displacement_px)) return "still_max_displacement_px must be > 0";
  if (!(still_displacement_quantile > 0.0 && still_displacement_quantile <= 1.0))
    return "still_displacement_quantile must be in (0, 1]";
  if (still_min_frames < 2) return "still_min_frames must be >= 2";
  if (still_min_tracked_features < 1) return "still_min_tracked_features must be >= 1";
  if (!pos(still_max_imu_gap_s)) return "still_max_imu_gap_s must be > 0";
  if (!pos(still_max_window_s)) return "still_max_window_s must be > 0";
  if (!pos(still_max_accel_std_m_s2)) return "still_max_accel_std_m_s2 must be > 0";
  if (!pos(still_max_gyro_std_rad_s)) return "still_max_gyro_std_rad_s must be > 0";
  if (!pos(init_roll_pitch_std_rad)) return "init_roll_pitch_std_rad must be > 0";
  if (!pos(init_yaw_std_rad)) return "init_yaw_std_rad must be > 0";
  if (!pos(init_pos_std_m)) return "init_pos_std_m must be > 0";
  if (!pos(init_vel_std_m_s)) return "init_vel_std_m_s must be > 0";
  if (!pos(init_bg_std_rad_s)) return "init_bg_std_rad_s must be > 0";
  if (!pos(init_ba_std_m_s2)) return "init_ba_std_m_s2 must be > 0";
  if (!pos(waiting_log_period_s)) return "waiting_log_period_s must be > 0";
  if (!pos(dynamic_retry_s)) return "dynamic_retry_s must be > 0";
  const std::string dyn = dynamic_init.validate();
  // validate() names a field, or explains itself in a sentence.
  if (!dyn.empty()) return "dynamic init option " + dyn + (dyn.find(' ') == std::string::npos ? " is invalid" : "");
  if (!pos(zupt.max_displacement_px)) return "zupt_max_displacement_px must be > 0";
  if (zupt.min_tracked_features < 1) return "zupt_min_tracked_features must be >= 1";
  if (!pos(zupt.velocity_std_m_s)) return "zupt_velocity_std_m_s must be > 0";
  if (!pos(zupt.chi2_multiplier)) return "zupt_chi2_multiplier must be > 0";
  if (zupt.persist_frames < 1) return "zupt_persist_frames must be >= 1";
  if (max_pending_frames < 1) return "max_pending_frames must be >= 1";
  if (!pos(max_frame_imu_wait_s)) return "max_frame_imu_wait_s must be > 0";
  if (!pos(max_speed_m_s)) return "max_speed_m_s must be > 0";
  if (!pos(max_gyro_bias_rad_s)) return "max_gyro_bias_rad_s must be > 0";
  if (!pos(max_accel_bias_m_s2)) return "max_accel_bias_m_s2 must be > 0";
  if (psd_check_period_frames < 1) return "psd_check_period_frames must be >= 1";
  const HealthMonitorOptions& h = health_monitor;
  if (!pos(h.window_s)) return "health_window_s must be > 0";
  if (h.min_gate_features < 1) return "health_min_gate_features must be >= 1";
  if (!(std::isfinite(h.max_gate_reject_fraction) && h.max_gate_reject_fraction > 0.0 && h.max_gate_reject_fraction < 1.0))
    return "health_max_gate_reject_fraction must be in (0, 1)";
  if (!(std::isfinite(h.max_nis_per_dof) && h.max_nis_per_dof > 1.0))
    return "health_max_nis_per_dof must be > 1 (its expectation is 1)";
  if (!pos(h.pos_growth_window_s)) return "health_pos_growth_window_s must be > 0";
  if (!pos(h.max_pos_std_growth_m_s)) return "health_max_pos_std_growth_m_s must be > 0";
  if (!(std::isfinite(h.release_fraction) && h.release_fraction >= 0.0 && h.release_fraction <= 1.0))
    return "health_release_fraction must be in [0, 1]";
  if (!(std::isfinite(h.diverged_after_s) && h.diverged_after_s >= 0.0)) return "health_diverged_after_s must be >= 0";
  return "";
}

void EstimatorOptions::print(std::ostream& os) const {
  const ImuNoise& n = propagator.noise;
  os << "EstimatorOptions:\n"
     << "  gravity_in_w [m/s^2]: " << propagator.gravity_in_w.transpose() << "\n"
     << "  gyro_noise_density: " << n.gyro_noise_density << "  accel_noise_density: " << n.accel_noise_density
     << "  gyro_random_walk: " << n.gyro_random_walk << "  accel_random_walk: " << n.accel_random_walk << "\n"
     << "  imu_buffer_capacity: " << imu_buffer_capacity << "  max_abs_gyro_rad_s: " << max_abs_gyro_rad_s
     << "  max_abs_accel_m_s2: " << max_abs_accel_m_s2 << "\n"
     << "  imu_warn_dt_s: " << propagator.warn_dt_s << "  imu_max_dt_s: " << propagator.max_dt_s
     << "  imu_gap_gyro_std_rad_s: " << propagator.gap_gyro_std_rad_s
     << "  imu_gap_accel_std_m_s2: " << propagator.gap_accel_std_m_s2 << "\n"
     << "  q_b_c (w x y z): " << extrinsics.q_b_c.w() << " " << extrinsics.q_b_c.vec().transpose()
     << "  p_c_in_b [m]: " << extrinsics.p_c_in_b.transpose() << "\n"
     << "  estimate_extrinsics: " << estimate_extrinsics << "  extrinsic_rot_std_rad: " << extrinsic_rot_std_rad
     << "  extrinsic_pos_std_m: " << extrinsic_pos_std_m << "\n"
     << "  estimate_intrinsics: " << estimate_intrinsics
     << (estimate_intrinsics && camera.width() == 0 ? " (no camera model given: intrinsics fixed)" : "")
     << "  intrinsics std: focal_px " << intrinsics_focal_std_px << " center_px " << intrinsics_center_std_px
     << " radial " << intrinsics_radial_std << " tangential " << intrinsics_tangential_std
     << "  max_focal_change: " << max_focal_change << "\n"
     << "  estimate_time_offset: " << estimate_time_offset << "  time_offset_std_s: " << time_offset_std_s
     << "  max_time_offset_s: " << max_time_offset_s << "\n"
     << "  focal_length_px: " << focal_length_px << "  pixel_noise_std_px: " << pixel_noise_std_px
     << "  chi2_multiplier: " << chi2_multiplier << "  use_fej: " << use_fej << "\n"
     << "  max_clones: " << max_clones << "  max_track_length: " << max_track_length
     << "  min_track_length: " << min_track_length << "  pruning: " << toString(pruning) << "\n"
     << "  keyframe_min_translation_m: " << keyframe_min_translation_m
     << "  keyframe_min_rotation_rad: " << keyframe_min_rotation_rad << "\n"
     << "  max_map_features: " << max_map_features << "  max_features_per_update: " << max_features_per_update
     << "  max_tracked_features_per_update: " << max_tracked_features_per_update
     << "  max_slam_features: " << max_slam_features << "  slam_max_relative_std: " << slam_max_relative_std
     << "  slam_point_drift_px: " << slam_point_drift_px << "\n"
     << "  min_parallax_rad: " << min_parallax_rad << "  min_depth_m: " << min_depth_m
     << "  max_depth_m: " << max_depth_m << "  max_reprojection_px: " << max_reprojection_px
     << "  triangulation_max_iterations: " << triangulation_max_iterations << "\n"
     << "  still_max_displacement_px: " << still_max_displacement_px << "  still_displacement_quantile: " << still_displacement_quantile
     << "  still_min_frames: " << still_min_frames
     << "  still_min_tracked_features: " << still_min_tracked_features
     << "  still_max_imu_gap_s: " << still_max_imu_gap_s << "  still_max_window_s: " << still_max_window_s << "\n"
     << "  still_max_accel_std_m_s2: " << still_max_accel_std_m_s2
     << "  still_max_gyro_std_rad_s: " << still_max_gyro_std_rad_s << "\n"
     << "  init std: roll_pitch_rad " << init_roll_pitch_std_rad << " yaw_rad " << init_yaw_std_rad << " pos_m "
     << init_pos_std_m << " vel_m_s " << init_vel_std_m_s << " bg_rad_s " << init_bg_std_rad_s << " ba_m_s2 "
     << init_ba_std_m_s2 << "\n"
     << "  zupt: enabled " << zupt.enabled << " max_displacement_px " << zupt.max_displacement_px
     << " min_tracked_features " << zupt.min_tracked_features << " velocity_std_m_s " << zupt.velocity_std_m_s
     << " chi2_multiplier " << zupt.chi2_multiplier << " persist_frames " << zupt.persist_frames << "\n"
     << "  waiting_log_period_s: " << waiting_log_period_s << "  max_pending_frames: " << max_pending_frames
     << "  max_frame_imu_wait_s: " << max_frame_imu_wait_s << "\n"
     << "  max_speed_m_s: " << max_speed_m_s << "  max_gyro_bias_rad_s: " << max_gyro_bias_rad_s
     << "  max_accel_bias_m_s2: " << max_accel_bias_m_s2 << "  psd_check_period_frames: " << psd_check_period_frames
     << "\n"
     << "  health monitor: enabled " << health_monitor.enabled << " window_s " << health_monitor.window_s
     << " min_gate_features " << health_monitor.min_gate_features << " max_gate_reject_fraction "
     << health_monitor.max_gate_reject_fraction << " max_nis_per_dof " << health_monitor.max_nis_per_dof << "\n"
     << "    pos_growth_window_s " << health_monitor.pos_growth_window_s << " max_pos_std_growth_m_s "
     << health_monitor.max_pos_std_growth_m_s << " release_fraction " << health_monitor.release_fraction
     << " diverged_after_s " << health_monitor.diverged_after_s << "\n"
     << "  init_mode: " << toString(init_mode) << "  dynamic: window_s " << dynamic_init.window_duration_s
     << " min_window_s " << dynamic_init.min_window_s << " min_parallax_deg " << dynamic_init.min_parallax_deg
     << " min_tracks " << dynamic_init.min_tracks << " max_scale_rel_std " << dynamic_init.max_scale_rel_std
     << " max_reproj_rms_px " << dynamic_init.max_reproj_rms_px << " retry_s " << dynamic_retry_s
     << " keep_window " << (dynamic_init.keep_window ? "true" : "false") << " max_window_s "
     << dynamic_init.max_window_s << "\n";
}

}  // namespace mono_msckf
