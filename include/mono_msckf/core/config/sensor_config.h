// Camera and IMU calibration values as read from a configuration (before they become a camera model
// and filter noise): one place that knows the EuRoC (sensor.yaml, T_BS) and Kalibr (camchain,
// T_cam_imu) spellings, so a user can paste either without conversion.
//
// Keys under the given prefix (default "camera" / "imu"):
//   camera/camera_model               pinhole
//   camera/distortion_model           radtan | radial-tangential | equidistant | none
//   camera/intrinsics                 [fu, fv, cu, cv] px
//   camera/distortion_coefficients    radtan [k1, k2, p1, p2]; equidistant [k1, k2, k3, k4]
//   camera/resolution                 [width, height] px
//   camera/rate_hz                    nominal frame rate (optional, used for drop detection)
//   camera/T_BS  (EuRoC, camera->body)   XOR   camera/T_cam_imu (Kalibr, body->camera): 4x4, row-major
//   camera/timeshift_cam_imu_s        t_imu = t_cam + shift (Kalibr's timeshift_cam_imu), optional
//   imu/gyroscope_noise_density, imu/gyroscope_random_walk,
//   imu/accelerometer_noise_density, imu/accelerometer_random_walk   (EuRoC / Kalibr units)
//   imu/rate_hz                       nominal IMU rate
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/config/param_source.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

struct CameraCalibrationParams {
  std::string camera_model = "pinhole";
  std::string distortion_model = "radtan";  // normalized: radtan | equidistant | none
  double fu = 0.0, fv = 0.0, cu = 0.0, cv = 0.0;  // px
  std::vector<double> distortion;                  // see distortion_model
  int width = 0, height = 0;                       // px
  double rate_hz = 0.0;                            // 0 = unknown
  double timeshift_cam_imu_s = 0.0;
  Eigen::Matrix4d T_B_C = Eigen::Matrix4d::Identity();  // camera frame -> body (IMU) frame
  std::string source;                              // where it was read from, for the start-up print

  std::string validate() const;
  std::string print() const;
};

struct ImuCalibrationParams {
  ImuNoise noise;
  double rate_hz = 200.0;
  std::string source;

  std::string validate() const { return noise.validate(); }
  std::string print() const;
};

// Reads the camera block under `prefix`. Exactly one of T_BS / T_cam_imu must be present.
void readCameraCalibration(ParamReader* reader, const std::string& prefix, CameraCalibrationParams* out);
void readImuCalibration(ParamReader* reader, const std::string& prefix, ImuCalibrationParams* out);

// Kalibr camchain file (camchain-imucam.yaml): cam0's intrinsics, distortion, resolution, T_cam_imu.
bool loadKalibrCamchain(const std::string& path, const std::string& cam, CameraCalibrationParams* out,
                        std::string* error);
// EuRoC ASL sensor files: mav0/cam0/sensor.yaml and mav0/imu0/sensor.yaml.
bool loadEurocCameraYaml(const std::string& path, CameraCalibrationParams* out, std::string* error);
bool loadEurocImuYaml(const std::string& path, ImuCalibrationParams* out, std::string* error);

// Nearest proper rotation in the upper 3x3 and an exact [0 0 0 1] last row: calibration files carry
// 9-12 digits, and the filter wants an orthonormal R_b_c.
Eigen::Matrix4d cleanRigidTransform(const Eigen::Matrix4d& T);
// Inverse of a rigid transform.
Eigen::Matrix4d invertRigidTransform(const Eigen::Matrix4d& T);

}  // namespace mono_msckf
