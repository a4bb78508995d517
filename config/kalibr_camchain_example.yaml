# Example Kalibr camera-IMU calibration (camchain-imucam.yaml, as written by `kalibr_calibrate_imu_camera`),
# here filled with EuRoC's cam0 values so that it describes the same rig as config/euroc.yaml.
# Use it with:   calibration_file: /path/to/camchain-imucam.yaml   (in the config), or
#                roslaunch mono_msckf euroc.launch calibration_file:=/path/to/camchain-imucam.yaml
# Fields read: cam0/T_cam_imu (body/IMU -> camera, 4x4), camera_model, intrinsics [fu fv cu cv],
# distortion_model (radtan | equidistant), distortion_coeffs, resolution [w h], timeshift_cam_imu (s).
cam0:
  T_cam_imu:
  - [0.0148655429818, 0.999557249008, -0.0257744366974, 0.065222909536]
  - [-0.999880929698, 0.0149672133247, 0.00375618835797, -0.020706385493]
  - [0.00414029679422, 0.025715529948, 0.999660727178, -0.00805460246]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: []
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
  timeshift_cam_imu: 0.0
