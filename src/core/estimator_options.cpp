#include "mono_msckf/core/estimator_options.h"

#include <cmath>

namespace mono_msckf {

const char* toString(InitMode m) {
  switch (m) {
    case InitMode::kAuto: return "auto";
    case InitMode::kStatic: return "static";
    case InitMode::kDynamic: return "dynamic";
  }
  return "unknown";
}

const OptionList<EstimatorOptions>& estimatorOptionList() {
  using O = EstimatorOptions;
  using checks::any;
  using checks::atLeast;
  using checks::positive;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    // IMU model and propagation
    l.nest("", &O::propagator, propagatorOptionList())
        .add("imu_buffer_capacity", &O::imu_buffer_capacity, atLeast<std::size_t>(10), "count",
             "IMU samples kept (20 s at 200 Hz), oldest dropped first")
        .add("max_abs_gyro_rad_s", &O::max_abs_gyro_rad_s, positive<double>(), "rad/s",
             "readings beyond are sensor faults, dropped")
        .add("max_abs_accel_m_s2", &O::max_abs_accel_m_s2, positive<double>(), "m/s^2",
             "readings beyond are sensor faults, dropped")
        .nest("imu_noise_", &O::imu_noise, imuNoiseMeterOptionList());
    // Camera-IMU extrinsics (the value itself comes from camera/T_BS or T_cam_imu)
    l.add("estimate_extrinsics", &O::estimate_extrinsics, any<bool>(), "", "estimate them online (in the error state)")
        .add("extrinsic_rot_std_rad", &O::extrinsic_rot_std_rad, positive<double>(), "rad",
             "initial std of the extrinsic rotation (body-frame error)")
        .add("extrinsic_pos_std_m", &O::extrinsic_pos_std_m, positive<double>(), "m",
             "initial std of the extrinsic translation");
    // Camera intrinsics theta = [fx fy cx cy + 4 distortion coefficients]
    l.add("estimate_intrinsics", &O::estimate_intrinsics, any<bool>(), "",
          "calibrate focal lengths, principal point and distortion online (needs a camera model)")
        .add("intrinsics_focal_std_px", &O::intrinsics_focal_std_px, positive<double>(), "px", "initial std of fx, fy")
        .add("intrinsics_center_std_px", &O::intrinsics_center_std_px, positive<double>(), "px",
             "initial std of cx, cy")
        .add("intrinsics_radial_std", &O::intrinsics_radial_std, positive<double>(), "",
             "initial std of k1, k2 (radtan) or k1..k4 (equidistant)")
        .add("intrinsics_tangential_std", &O::intrinsics_tangential_std, positive<double>(), "",
             "initial std of p1, p2 (radtan)")
        .add("max_focal_change", &O::max_focal_change, checks::interval(0.0, true, 1.0, true), "",
             "implausible beyond this relative focal change, a principal point outside the image's central "
             "half or distortion folding back inside the image: intrinsics reset to the config");
    // Camera-IMU time offset t_d (image taken at t_cam + camera/timeshift_cam_imu_s + t_d)
    l.add("estimate_time_offset", &O::estimate_time_offset, any<bool>(), "",
          "estimate t_d online (cameras not hardware-synchronized)")
        .add("time_offset_std_s", &O::time_offset_std_s, positive<double>(), "s", "initial std of t_d")
        .add("max_time_offset_s", &O::max_time_offset_s, positive<double>(), "s",
             "|t_d| beyond is implausible: reset to 0 with a warning");
    // Measurement model
    l.add("pixel_noise_std_px", &O::pixel_noise_std_px, positive<double>(), "px",
          "std of one image coordinate (with pixel_noise_adaptive: the least noise used; raised at a start whose first features' NIS asks for more)")
        .nest("pixel_noise_", &O::pixel_noise, pixelNoiseOptionList())
        .add("chi2_multiplier", &O::chi2_multiplier, positive<double>(), "",
             "feature gate: r' S^-1 r < multiplier x chi2_0.95(dof)")
        .add("use_fej", &O::use_fej, any<bool>(), "",
             "first-estimate Jacobians for propagation and clones (keeps yaw unobservable)");
    // Sliding window and track management (paper 6.3)
    l.nest("", &O::window, windowOptionList())
        .add("max_track_length", &O::max_track_length, atLeast(4), "frames",
             "a track this long is used while still tracked")
        .add("min_track_length", &O::min_track_length, atLeast(3), "frames",
             "observations needed to use a feature (2 leave 1 row after the nullspace projection)")
        .add("max_map_features", &O::max_map_features, atLeast<std::size_t>(10), "count",
             "tracks kept at most (bounded memory)")
        .add("max_features_per_update", &O::max_features_per_update, atLeast(1), "count",
             "features used in one update at most (hard cap)")
        .add("max_tracked_features_per_update", &O::max_tracked_features_per_update, atLeast(1), "count",
             "still-tracked tracks at max length used per frame at most; the rest wait a frame (spreads the "
             "synchronized spikes: p95 6.6 -> 2.3 ms, same ATE)")
        .add("max_slam_features", &O::max_slam_features, checks::within(0, 200), "count",
             "long tracks kept in the state as SLAM features at most; 0: MSCKF features only")
        .add("slam_max_relative_std", &O::slam_max_relative_std, positive<double>(), "",
             "a track becomes a SLAM feature only if its point's std <= this x its distance")
        .add("slam_point_drift_px", &O::slam_point_drift_px, atLeast(0.0), "px/sqrt(frame)",
             "slowly varying track error as a random walk of a SLAM point across the view");
    // Triangulation
    l.nest("", &O::triangulation, triangulationOptionList());
    // Static initialization (paper Algorithm 1)
    l.nest("", &O::static_init, staticInitOptionList())
        .add("waiting_log_period_s", &O::waiting_log_period_s, positive<double>(), "s",
             "throttle of the \"waiting for a still scene\" message");
    // Zero-velocity update while the scene is still
    l.nest("zupt_", &O::zupt, zeroVelocityOptionList());
    // Frames waiting for their IMU (the filter's and the image nodelet's queue)
    l.add("max_pending_frames", &O::max_pending_frames, atLeast<std::size_t>(1), "count",
          "frames (images in the image nodelet) waiting for the IMU covering their time, at most; the oldest "
          "leave beyond")
        .add("max_frame_imu_wait_s", &O::max_frame_imu_wait_s, checks::interval(0.0, true, 10.0, false), "s",
             "a frame waiting longer than this (in newer-frame time) leaves the queue: the filter drops it, the "
             "front-end tracks it without the gyro prediction (5x play on a busy machine: IMU may lag)");
    // Health: a failed check resets the filter
    l.nest("", &O::health_limits, healthLimitsOptionList())
        .add("psd_check_period_frames", &O::psd_check_period_frames, atLeast(1), "frames",
             "full covariance (LDLT) check every N frames; finiteness and diagonal every frame")
        .nest("health_", &O::health_monitor, healthMonitorOptionList());
    // Initialization
    l.addEnum<InitMode>("init_mode", &O::init_mode,
                        {{"auto", InitMode::kAuto}, {"static", InitMode::kStatic}, {"dynamic", InitMode::kDynamic}},
                        "auto: a still scene or motion, whichever succeeds first")
        .add("dynamic_retry_s", &O::dynamic_retry_s, positive<double>(), "s",
             "data time between two dynamic attempts (each ~20-70 ms of CPU)")
        .nest("dynamic_", &O::dynamic_init, dynamicInitOptionList());
    // Rules across fields
    l.rule("max_track_length > min_track_length", [](const O& o) {
       return o.max_track_length > o.min_track_length ? std::string() : "max_track_length must be > min_track_length";
     })
        .rule("dynamic_gravity_norm_tolerance_m_s2 < gravity_m_s2", [](const O& o) {
          return o.dynamic_init.gravity_norm_tolerance_m_s2 < o.propagator.gravity_in_w.norm()
                     ? std::string()
                     : "dynamic_gravity_norm_tolerance_m_s2 must be < gravity_m_s2";
        })
        .rule("max_track_length <= max_clones (else tracks lose observations to pruning)", [](const O& o) {
          return o.max_track_length <= o.window.max_clones
                     ? std::string()
                     : "max_track_length must be <= max_clones (else tracks lose observations to pruning)";
        })
;
    return l;
  }();
  return list;
}

namespace {
bool pos(double v) { return std::isfinite(v) && v > 0.0; }
}  // namespace

std::string EstimatorOptions::validate() const {
  std::vector<std::string> e = estimatorOptionList().errors(*this);
  // What comes from the calibration (camera/, imu/), not from estimator/ keys.
  const std::string noise = propagator.noise.validate();
  if (!noise.empty()) e.push_back("imu noise: " + noise);
  if (!extrinsics.q_b_c.allFinite() || std::fabs(extrinsics.q_b_c.norm() - 1.0) > 1e-6)
    e.push_back("extrinsics.q_b_c must be a finite unit quaternion");
  if (!extrinsics.p_c_in_b.allFinite()) e.push_back("extrinsics.p_c_in_b must be finite");
  if (camera.width() > 0) {
    const std::string cam = camera.validate();
    if (!cam.empty()) e.push_back("camera: " + cam);
  }
  if (!pos(focal_length_px)) e.push_back("focal_length_px must be > 0");
  std::string out;
  for (const auto& m : e) out += (out.empty() ? "" : "\n") + m;
  return out;
}

void EstimatorOptions::print(std::ostream& os) const {
  const ImuNoise& n = propagator.noise;
  os << "EstimatorOptions:\n"
     << "  from the calibration: q_b_c (w x y z) " << extrinsics.q_b_c.w() << " " << extrinsics.q_b_c.vec().transpose()
     << ", p_c_in_b [m] " << extrinsics.p_c_in_b.transpose() << ", focal_length_px " << focal_length_px
     << (estimate_intrinsics && camera.width() == 0 ? ", no camera model (intrinsics fixed)" : "") << "\n"
     << "  imu noise: gyro " << n.gyro_noise_density << " accel " << n.accel_noise_density << " gyro walk "
     << n.gyro_random_walk << " accel walk " << n.accel_random_walk << "\n";
  estimatorOptionList().print(os, *this);
}

}  // namespace mono_msckf
