// Every parameter of the back-end (filter + static initialization), with its unit.
// Defaults suit EuRoC (ADIS16448 IMU at 200 Hz, 752x480 camera at 20 Hz, f ~ 460 px).
#pragma once

#include <cstddef>
#include <ostream>
#include <string>

#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/filter/health.h"
#include "mono_msckf/core/filter/health_monitor.h"
#include "mono_msckf/core/filter/pixel_noise.h"
#include "mono_msckf/core/filter/triangulate.h"
#include "mono_msckf/core/filter/window.h"
#include "mono_msckf/core/filter/zero_velocity.h"
#include "mono_msckf/core/imu/imu_noise_meter.h"
#include "mono_msckf/core/imu/propagator.h"
#include "mono_msckf/core/init/dynamic_init.h"
#include "mono_msckf/core/init/static_init.h"
#include "mono_msckf/core/types/extrinsics.h"

namespace mono_msckf {

// How the filter starts (issue 10): kStatic waits for a still scene (init/static_init.h), kDynamic
// initializes from motion (init/dynamic_init.h), kAuto takes whichever succeeds first: a scene that
// is turning still is left to the static initializer until it has had static_init.min_frames to decide.
enum class InitMode { kAuto, kStatic, kDynamic };
const char* toString(InitMode m);

struct EstimatorOptions {
  // --- IMU model and propagation --------------------------------------------------------------
  PropagatorOptions propagator;                 // gravity (m/s^2), noise densities, transition model
  std::size_t imu_buffer_capacity = 4000;       // samples (20 s at 200 Hz), oldest dropped first
  double max_abs_gyro_rad_s = 35.0;             // readings beyond are sensor faults
  double max_abs_accel_m_s2 = 200.0;
  ImuNoiseMeterOptions imu_noise;               // densities raised to what a vibrating IMU shows
                                                //   (imu/imu_noise_meter.h)

  // --- Camera-IMU extrinsics --------------------------------------------------------------------
  Extrinsics extrinsics;                        // q_b_c, p_c_in_b (EuRoC T_BS semantics)
  bool estimate_extrinsics = true;              // false: fixed, not in the error state
  double extrinsic_rot_std_rad = 0.005;         // initial std of dtheta_bc (body-frame error)
  double extrinsic_pos_std_m = 0.005;           // initial std of p_c_in_b

  // --- Camera intrinsics (filter/state.h: theta = [fx fy cx cy d0..d3], filter/measurement.h) ----
  CameraModel camera;                           // the calibration the features were undistorted with;
                                                //   none given (resolution 0): intrinsics stay fixed
  bool estimate_intrinsics = true;              // false, or no camera: fixed, not in the error state
  double intrinsics_focal_std_px = 1.0;         // initial std of fx, fy
  double intrinsics_center_std_px = 1.0;        // initial std of cx, cy
  double intrinsics_radial_std = 0.01;          // initial std of k1, k2 (radtan) / k1..k4 (equidistant)
  double intrinsics_tangential_std = 0.001;     // initial std of p1, p2 (radtan)
  double max_focal_change = 0.05;               // implausible: a focal length this far (relative) from
                                                //   the configured one, a principal point outside the
                                                //   central half of the image, or distortion that folds
                                                //   back inside the image: intrinsics reset to the config
  // True when the intrinsics are estimated: asked for and a camera given.
  bool intrinsicsEstimated() const { return estimate_intrinsics && camera.width() > 0; }

  // --- Camera-IMU time offset (filter/state.h: t_d, on top of the configured timeshift) ---------
  bool estimate_time_offset = true;             // false: t_d fixed at 0, not in the error state
  double time_offset_std_s = 0.01;              // initial std of t_d (a camera not hardware-
                                                //   synchronized is typically a few ms off)
  double max_time_offset_s = 0.1;               // |t_d| beyond this is implausible: t_d is reset to 0
                                                //   (the configured timeshift) with a warning

  // --- Measurement model ------------------------------------------------------------------------
  double focal_length_px = 460.0;               // converts pixel figures to normalized coordinates
  double pixel_noise_std_px = 0.5;              // std of one image coordinate; with pixel_noise.adaptive
                                                //   the least noise used (filter/pixel_noise.h).
                                                //   Renders, 60 s, 12 runs: 1.0 px 0.0085 m, 0.5 px
                                                //   0.0071 m; below ~0.3 px blurred renders lose track
  PixelNoiseOptions pixel_noise;                // raised at a start whose first features' NIS asks
  double chi2_multiplier = 1.0;                 // gate: r' S^-1 r < multiplier * chi2_0.95(dof)
  bool use_fej = true;                          // first-estimate Jacobians (propagation + clones): keeps yaw
                                                //   unobservable (test_estimator_nees; README)

  // --- Sliding window and track management (paper 6.3) -----------------------------------------
  WindowOptions window;                         // max_clones, pruning (filter/window.h)
  int max_track_length = 20;                    // frames; a track this long is used while tracked
  int min_track_length = 3;                     // observations needed to use a feature
  std::size_t max_map_features = 3000;          // tracks kept at most (bounded memory)
  int max_features_per_update = 400;            // features used in one update at most (hard cap)
  int max_tracked_features_per_update = 25;     // still-tracked tracks at max length used per frame
                                                //   at most; the rest wait for the next frame (spreads
                                                //   the synchronized spikes: p95 6.6 -> 2.3 ms, same ATE)
  int max_slam_features = 40;                   // SLAM features (filter/landmark_update.h) kept in the
                                                //   state at most; 0: MSCKF features only (README)
  double slam_max_relative_std = 0.05;          // a track becomes a SLAM feature only if its point's std
                                                //   is at most this fraction of its distance
  double slam_point_drift_px = 0.1;             // track error that varies along a track, as a random walk of
                                                //   the point across the view [px per sqrt(frame)]: each frame
                                                //   adds (drift / f * distance)^2 to the point's variance

  // --- Triangulation (filter/triangulate.h; its focal_px is filled from focal_length_px) -------
  TriangulationOptions triangulation;

  // --- Static initialization (paper Algorithm 1) ------------------------------------------------
  StaticInitOptions static_init;                // still-scene test and the initial covariance (init/static_init.h)
  InitMode init_mode = InitMode::kAuto;
  DynamicInitOptions dynamic_init;              // its focal_px, imu_noise and gravity_norm_m_s2
                                                //   are overwritten from the options above (one
                                                //   source for each); its pixel_noise_px is its own
  double dynamic_retry_s = 0.5;                 // data time between two dynamic attempts (~0.5 s
                                                //   of CPU each: not every frame)
  double waiting_log_period_s = 2.0;            // throttle of the "waiting for still scene" message

  // --- Zero-velocity update while the scene is still (filter/zero_velocity.h) -------------------
  ZeroVelocityOptions zupt;                     // enabled, max_displacement_px 0.5, min_tracked 20,
                                                //   velocity_std_m_s 0.01, chi2_multiplier 1

  // --- Frames waiting for their IMU (core/imu/imu_wait_queue.h; the image nodelet's queue too) -----
  std::size_t max_pending_frames = 20;          // frames waiting at most (1 s at 20 Hz); the oldest leave beyond
  double max_frame_imu_wait_s = 1.0;            // a frame waiting longer than this (newer-frame time) leaves
                                                //   the queue: the filter drops it, the front-end tracks it
                                                //   without the gyro (5x play on a busy machine: IMU may lag)

  // --- Health -----------------------------------------------------------------------------------
  HealthLimits health_limits;                   // speed and bias limits (filter/health.h)
  int psd_check_period_frames = 10;             // full (LDLT) covariance check every N frames;
                                                //   finiteness and diagonal are checked every frame
  HealthMonitorOptions health_monitor;          // divergence symptoms (filter/health_monitor.h): gate
                                                //   rejections, update NIS, position std growth;
                                                //   kDegraded, then kDiverged after diverged_after_s

  // Empty when valid, otherwise every bad value, one per line, each naming its key.
  std::string validate() const;
  void print(std::ostream& os) const;

  double pixelToNormalized(double px) const { return px / focal_length_px; }
};

// Every key under estimator/ with its check, unit and meaning (config/option_list.h); the defaults
// are the initializers above. docs/parameters.md is generated from it.
const OptionList<EstimatorOptions>& estimatorOptionList();

}  // namespace mono_msckf
