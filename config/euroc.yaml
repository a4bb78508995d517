# mono_msckf configuration for the EuRoC MAV dataset (VI-Sensor: MT9M034 cam0 752x480 @ 20 Hz,
# ADIS16448 IMU @ 200 Hz). Read by the offline runner (scripts/offline --config) and loaded into
# each nodelet's private namespace by launch/euroc.launch. Every key is required unless it says
# "optional"; a missing or invalid key stops the run with a message naming it.
# Plain YAML (no "%YAML:1.0" line) so that rosparam can load it too.

# --- Camera calibration (EuRoC mav0/cam0/sensor.yaml) ----------------------------------------------
camera:
  camera_model: pinhole                 # optional; only pinhole projection is supported
  distortion_model: radtan              # radtan (= radial-tangential, plumb_bob) | equidistant (= fisheye) | none
  intrinsics: [458.654, 457.296, 367.215, 248.375]   # [fu, fv, cu, cv] px
  distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]  # radtan [k1 k2 p1 p2]; equidistant [k1 k2 k3 k4]
  resolution: [752, 480]                # [width, height] px; images of another size are dropped
  rate_hz: 20.0                         # nominal frame rate [Hz]; gaps longer than 1.5 periods are logged as dropped frames
  timeshift_cam_imu_s: 0.0              # optional; t_imu = t_cam + shift [s] (Kalibr's timeshift_cam_imu)
  # Camera -> body (IMU) transform, row-major 4x4 (EuRoC's T_BS: p_in_body = T_BS * p_in_cam).
  # Give exactly one of T_BS or T_cam_imu (Kalibr: body/IMU -> camera, p_in_cam = T_cam_imu * p_in_imu).
  T_BS: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
  # optional: a Kalibr camchain-imucam.yaml (cam0 used); replaces every value above. A relative
  # path is relative to this file. Example: kalibr_camchain: kalibr_camchain_example.yaml
  kalibr_camchain: ""

# --- IMU noise (EuRoC mav0/imu0/sensor.yaml, ADIS16448; continuous-time densities) -------------------
imu:
  gyroscope_noise_density: 1.6968e-04      # rad/s/sqrt(Hz)     gyro white noise
  gyroscope_random_walk: 1.9393e-05        # rad/s^2/sqrt(Hz)   gyro bias diffusion
  accelerometer_noise_density: 2.0000e-3   # m/s^2/sqrt(Hz)     accel white noise
  accelerometer_random_walk: 3.0000e-3     # m/s^3/sqrt(Hz)     accel bias diffusion
  rate_hz: 200.0                           # nominal IMU rate [Hz]

# --- Front-end (ImageProcessorNodelet / offline runner) ----------------------------------------------
frontend:
  detector:                   # Shi-Tomasi corners on a grid, masked around live tracks
    grid_rows: 4              # grid cells vertically [count]
    grid_cols: 5              # grid cells horizontally [count]
    max_features: 150         # features in the whole image at most [count]
    min_features_per_cell: 4  # a cell with fewer live tracks is refilled [count]
    min_distance_px: 20.0     # minimum distance between two features [px]
    quality_level: 0.001      # corner response >= this * best response of the cell [ratio]
    block_size_px: 3          # structure-tensor window [px]
    border_px: 8              # no detection closer than this to the image edge [px]
    pyramid_level: 1          # 0: corner response at full resolution; 1: on the half-resolution image
  klt:                        # pyramidal Lucas-Kanade tracking, seeded by the gyro rotation
    window_px: 21             # square search window at every level [px]
    pyramid_levels: 3         # levels including full resolution [count]
    max_iterations: 30        # per level [count]
    epsilon_px: 0.01          # stop when an iteration moves less than this [px]
    min_eig_threshold: 1.0e-4 # rejects textureless windows (OpenCV minEigThreshold) [unitless]
    forward_backward: true    # track back and compare [bool]
    fb_threshold_px: 1.0      # max forward-backward error [px]
    border_px: 2              # tracked points closer than this to the edge are dropped [px]
  ransac:                     # outlier rejection on tracked pairs
    method: two_point         # none | two_point (gyro-compensated 2-point) | essential (5-point)
    threshold_px: 1.0         # inlier: epipolar distance below this [px at the focal length]
    confidence: 0.99          # probability of an outlier-free sample (adaptive iterations) [0..1]
    max_iterations: 200       # [count]
    static_displacement_px: 1.0  # median rotation-compensated motion below this: pure-rotation model [px]
    min_pairs: 8              # fewer tracked pairs: keep all (not enough to judge) [count]
    seed: 12345               # random seed (deterministic results) [integer >= 0]
  orb_gate:                   # ORB descriptor distance gate (paper section 5)
    enabled: true             # false = the paper's "no gate" baseline [bool]
    orientation: gyro         # pattern orientation: none (upright) | intensity_centroid (ORB) | gyro (in-image roll from the gyro)
    matched_peak: 8.0         # peak of the matched-pair Hamming distance distribution [bits]
    matched_sigma: 6.8        # its spread [bits]
    unmatched_peak: 127.0     # peak of the unmatched-pair distribution [bits]
    unmatched_sigma: 32.0     # its spread [bits]
    box_px: 5                 # side of the box whose sums the binary tests compare (odd) [px]
  equalization: none          # none | histogram | clahe (image equalization before tracking)
  clahe_clip_limit: 2.0       # CLAHE contrast limit (only with equalization: clahe) [unitless]
  use_gyro_prediction: true   # seed KLT with the gyro-predicted feature position [bool]
  max_rotation_rad: 0.35      # larger rotation between two frames resets the tracks [rad]
  max_frame_gap_s: 0.5        # longer gap between two frames resets the tracks [s]
  max_gyro_extrapolation_s: 0.03  # the gyro may lag the image by this much (last reading held) [s]
  min_mean_intensity: 8.0     # darker image (mean gray) gives no features [0..255]
  max_mean_intensity: 247.0   # brighter image gives no features [0..255]
  min_std_intensity: 3.0      # flatter image (gray std) gives no features [0..255]

# --- Back-end (MsckfNodelet / offline runner) ----------------------------------------------------------
estimator:
  # IMU model and propagation
  gravity_m_s2: 9.81                 # gravity magnitude; world z points up [m/s^2]
  transition_model: closed_form      # closed_form | paper_eq69 | first_order (error-state transition Phi)
  imu_warn_dt_s: 0.02                # an IMU step longer than this is bridged with a warning [s]
  imu_max_dt_s: 0.5                  # an IMU step longer than this is a gap: refused [s]
  imu_gap_gyro_std_rad_s: 0.1        # across a bridged step, the unmeasured rate's deviation from the straight line (1 sigma) [rad/s]
  imu_gap_accel_std_m_s2: 1.0        # across a bridged step, the unmeasured specific force's deviation (1 sigma) [m/s^2]
  imu_buffer_capacity: 4000          # IMU samples kept (20 s at 200 Hz) [count]
  max_abs_gyro_rad_s: 35.0           # readings beyond are sensor faults, dropped [rad/s]
  max_abs_accel_m_s2: 200.0          # readings beyond are sensor faults, dropped [m/s^2]
  # Camera-IMU extrinsics (the value itself comes from camera/T_BS or T_cam_imu)
  estimate_extrinsics: true          # estimate them online (in the error state) [bool]
  extrinsic_rot_std_rad: 0.005       # initial std of the extrinsic rotation [rad]
  extrinsic_pos_std_m: 0.005         # initial std of the extrinsic translation [m]
  # Camera intrinsics theta = [fx fy cx cy + 4 distortion coefficients], estimated online
  estimate_intrinsics: true          # calibrate focal lengths, principal point and distortion online [bool]
  intrinsics_focal_std_px: 1.0       # initial std of fx, fy [px]
  intrinsics_center_std_px: 1.0      # initial std of cx, cy [px]
  intrinsics_radial_std: 0.01        # initial std of k1, k2 (radtan) or k1..k4 (equidistant) [-]
  intrinsics_tangential_std: 0.001   # initial std of p1, p2 (radtan) [-]
  max_focal_change: 0.05             # implausible beyond this relative focal change, a principal point
                                     #   outside the image's central half or distortion folding back
                                     #   inside the image: intrinsics reset to the config [-]
  # Camera-IMU time offset t_d (on top of camera/timeshift_cam_imu_s: image taken at t_cam + shift + t_d)
  estimate_time_offset: true         # estimate t_d online (cameras not hardware-synchronized) [bool]
  time_offset_std_s: 0.01            # initial std of t_d [s]
  max_time_offset_s: 0.1             # |t_d| beyond is implausible: reset to 0 with a warning [s]
  # Measurement model
  pixel_noise_std_px: 1.0            # std of one image coordinate [px]
  chi2_multiplier: 1.0               # feature gate: r' S^-1 r < multiplier * chi2_0.95(dof) [unitless]
  use_fej: true                      # first-estimate Jacobians for propagation and clones (keeps yaw unobservable; README) [bool]
  # Sliding window and track management (paper 6.3)
  max_clones: 20                     # window size: camera clones kept [count]
  max_track_length: 20               # a track this long is used while still tracked [frames]
  min_track_length: 3                # observations needed to use a feature [frames]
  pruning: keyframe                  # oldest | keyframe: which clone leaves a full window
  keyframe_min_translation_m: 0.05   # keyframe pruning: a clone closer than this ... [m]
  keyframe_min_rotation_rad: 0.035   # ... and turned less than this is redundant [rad]
  max_map_features: 3000             # tracks kept at most (bounded memory) [count]
  max_features_per_update: 400       # features used in one update at most (hard cap) [count]
  max_tracked_features_per_update: 25  # still-tracked tracks at max length used per frame at most; the rest wait a frame [count]
  max_slam_features: 40              # long tracks kept in the state as SLAM features at most; 0: off [count]
  slam_max_relative_std: 0.05        # a track becomes a SLAM feature only if its point's std <= this x its distance [ratio]
  slam_point_drift_px: 0.1           # slowly varying track error as a random walk of a SLAM point across the view [px/sqrt(frame)]
  # Triangulation
  min_parallax_rad: 0.01             # largest ray angle between two observations must exceed this [rad]
  min_depth_m: 0.2                   # point depth in every observing camera at least [m]
  max_depth_m: 60.0                  # ... and at most [m]
  max_reprojection_px: 3.0           # rms reprojection error after refinement at most [px]
  triangulation_max_iterations: 10   # Gauss-Newton iterations [count]
  # Static initialization (paper Algorithm 1)
  still_max_displacement_px: 0.8     # max feature motion between frames to call the scene still [px]
  still_displacement_quantile: 0.8   # quantile of the track displacements judged, not the max (gain jitter) [1]
  still_min_frames: 18               # consecutive still frames before initializing (0.85 s at 20 Hz) [frames]
  still_min_tracked_features: 20     # fewer tracked features: cannot judge motion [count]
  still_max_imu_gap_s: 0.05          # a longer IMU gap in the still interval: wait [s]
  still_max_window_s: 3.0            # IMU averaged over at most the last this much of the still interval [s]
  still_max_accel_std_m_s2: 2.0      # accel std beyond this: not still (rotor vibration ~0.5) [m/s^2]
  still_max_gyro_std_rad_s: 0.1      # gyro std beyond this: not still [rad/s]
  init_roll_pitch_std_rad: 0.02      # initial std of roll and pitch [rad]
  init_yaw_std_rad: 1.0e-4           # initial std of yaw (unobservable, arbitrary) [rad]
  init_pos_std_m: 1.0e-4             # initial std of position [m]
  init_vel_std_m_s: 0.05             # initial std of velocity [m/s]
  init_bg_std_rad_s: 0.005           # initial std of the gyro bias [rad/s]
  init_ba_std_m_s2: 0.1              # initial std of the accelerometer bias [m/s^2]
  waiting_log_period_s: 2.0          # throttle of the "waiting for a still scene" message [s]
  # Zero-velocity update while the scene is still (pins v = 0 when no feature has parallax)
  zupt_enabled: true                 # apply v = 0 on still frames [bool]
  zupt_max_displacement_px: 0.5      # largest tracked-feature motion between frames to call a frame still [px]
  zupt_min_tracked_features: 20      # fewer tracked features: the image cannot tell [count]
  zupt_velocity_std_m_s: 0.01        # noise of the v = 0 measurement (vibration, KLT noise) [m/s]
  zupt_chi2_multiplier: 1.0          # gate: refused when v' S^-1 v > this x chi2_0.95(3) [-]
  zupt_persist_frames: 10            # still frames refused in a row, then applied with its noise raised to pass the gate [count]
  # Frame queue (IMU arriving after the image, as between nodelets)
  max_pending_frames: 10             # frames waiting for their IMU at most; oldest dropped beyond [count]
  max_frame_imu_wait_s: 0.5          # a frame waiting longer than this (in newer-frame time) is dropped [s]
  # Health (divergence checks; a failed check resets the filter)
  max_speed_m_s: 30.0                # [m/s]
  max_gyro_bias_rad_s: 0.5           # [rad/s]
  max_accel_bias_m_s2: 3.0           # [m/s^2]
  psd_check_period_frames: 10        # full covariance (LDLT) check every N frames; finiteness every frame [frames]
  # Health monitor: divergence symptoms while the numbers still look sane. A failing check makes the
  # output "degraded" (the filter keeps running); failing checks for health_diverged_after_s make it
  # "diverged" (reset). Gate and NIS are judged on every gate-tested feature, accepted or not.
  health_monitor_enabled: true       # run the three checks below [bool]
  health_window_s: 1.0               # sliding window of the gate and NIS statistics [s]
  health_min_gate_features: 30       # gate-tested features in the window for the two thresholds below; fewer: raised by this / n, under a third: not judged [count]
  health_max_gate_reject_fraction: 0.4  # more of them rejected by the chi-square gate: failing [0..1]
  health_max_nis_per_dof: 1.5        # their NIS r' S^-1 r per row above this: failing (expectation 1) [-]
  health_pos_growth_window_s: 2.0    # window of the position std growth [s]
  health_max_pos_std_growth_m_s: 0.1 # sqrt(trace P_pos) growing faster than this: failing [m/s]
  health_release_fraction: 0.5       # a failing check recovers below healthy + this x (threshold - healthy) [0..1]
  health_diverged_after_s: 1.5       # failing checks this long (data time): diverged, the caller resets [s]
  # Initialization: auto = a still scene or motion, whichever succeeds first; static; dynamic
  init_mode: auto                    # auto | static | dynamic
  dynamic_window_s: 1.5              # frames of the last this much are the dynamic initializer's window [s]
  dynamic_min_window_s: 1.0          # its keyframes must span at least this [s]
  dynamic_max_window_s: 2.5          # gentle motion (scale unobservable): later attempts look back up to this [s]
  dynamic_min_parallax_deg: 0.5      # rotation-compensated parallax of the SfM reference pair at least [deg]
  dynamic_min_tracks: 20             # tracks shared by that pair at least [count]
  dynamic_max_scale_rel_std: 0.15    # relative std of the metric scale at most (weak excitation: refused) [1]
  dynamic_max_reproj_rms_px: 2.0     # rms reprojection error of the window after optimization at most [px]
  dynamic_retry_s: 0.5               # data time between two dynamic attempts (each ~20-70 ms of CPU) [s]
  dynamic_keep_window: true          # the initializer's keyframes become the first clones, their tracks go on [bool]

# --- ROS adapters (nodelets only; all optional, defaults shown) --------------------------------------
ros:
  world_frame: world                 # odom / tf parent frame (gravity-aligned, z up)
  imu_frame: imu                     # body frame: odom child_frame_id, twist is expressed in it (REP-105)
  camera_frame: cam0                 # camera optical frame (z forward, x right, y down)
  publish_tf: true                   # world->imu and imu->camera on /tf [bool]
  publish_imu_rate_odom: false       # also publish odom_imu_rate at every IMU sample [bool]
  max_path_length: 20000             # poses kept in `path` [count]
  imu_queue_size: 1000               # IMU subscriber queue (5 s at 200 Hz: nothing lost at 5x play) [messages]
  image_queue_size: 20               # image subscriber queue [images]
  features_queue_size: 50            # features subscriber queue [frames]
  max_imu_wait_s: 1.0                # an image waits for IMU covering its time until a 1.0 s newer image arrives (5x play on a busy machine: IMU may lag) [s]
  time_jump_reset_s: 0.5             # a timestamp this far behind the newest may be a jump back (bag looped) [s]
  time_jump_ahead_s: 1.0             # a timestamp this far ahead of the newest may be a jump ahead (outage) [s]
  time_jump_confirm: 3               # messages continuing such a stamp that confirm the jump (reset); else it is a lone wild stamp, dropped [count]
  imu_inbox_capacity: 4000           # IMU samples waiting for a busy nodelet, at most; the oldest dropped with a counted warning [samples]
  diagnostics_period_s: 1.0          # diagnostics period (wall clock) [s]
  calibration_dir: ""                # msckf/write_calibration and shutdown write calibration_camchain.yaml + calibration_sensor.yaml here ("": $ROS_HOME or ~/.ros)
  test_throw_at_image: 0             # test hook: the image nodelet throws on its N-th image (0: off) [count]
