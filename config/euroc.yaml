# mono_msckf configuration for the EuRoC MAV dataset (VI-Sensor: MT9M034 cam0 752x480 @ 20 Hz,
# ADIS16448 IMU @ 200 Hz). Read by the offline runner (scripts/offline --config) and loaded into
# each nodelet's private namespace by launch/euroc.launch. The camera/ and imu/ keys are required
# unless they say "optional"; a missing or invalid key stops the run with a message naming it.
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

# --- Front-end, back-end and ROS adapter options ------------------------------------------------------
# Every key under frontend/, estimator/ and ros/ is optional: a key left out keeps its default, and
# the defaults suit EuRoC. All of them, with default, unit, valid range and meaning, are in
# docs/parameters.md; `scripts/offline --print-parameters yaml` prints them as a block to paste here,
# and `scripts/offline --set estimator/max_clones=30` changes one for a single run. A key that is not
# known, or a value outside its range, stops the run with a message naming it. For example:
#
# estimator:
#   max_slam_features: 0      # MSCKF features only (no SLAM features in the state)
# ros:
#   publish_imu_rate_odom: true
