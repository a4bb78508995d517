// The calibration as a run ended with it, written back in the two formats calibration.h reads, so a
// user can correct their calibration files: a Kalibr camchain (T_cam_imu, timeshift_cam_imu) and an
// EuRoC/ASL cam0 sensor.yaml (T_BS). The 1-sigma of every estimated quantity goes into comments
// above the values (both readers ignore comments); a quantity the filter keeps fixed says so.
#pragma once

#include <string>

#include <Eigen/Core>

#include "mono_msckf/core/camera/calibration.h"

namespace mono_msckf {

struct EstimatedCalibration {
  CameraCalibration camera;           // as the run ended with it (the configured values where fixed)
  bool intrinsics_estimated = false;
  // 1-sigma of [fx fy cx cy d0..d3] (camera/camera_model.h; the distortion entries unused without one).
  Eigen::Matrix<double, 8, 1> intrinsics_std = Eigen::Matrix<double, 8, 1>::Zero();
  bool extrinsics_estimated = false;
  // Covariance of [dtheta_bc (body frame, rad), dp_c_in_b (m)] (filter/state.h).
  Eigen::Matrix<double, 6, 6> extrinsics_cov = Eigen::Matrix<double, 6, 6>::Zero();
  double timeshift_cam_imu_s = 0.0;   // t_imu = t_cam + shift: configured + estimated t_d
  bool timeshift_estimated = false;
  double timeshift_std_s = 0.0;
  std::string provenance;             // one line for the header comment (what run, how many frames)
};

// False with the reason when the file cannot be written.
bool writeKalibrCamchain(const std::string& path, const EstimatedCalibration& c, std::string* error);
bool writeAslCameraYaml(const std::string& path, const EstimatedCalibration& c, std::string* error);

}  // namespace mono_msckf
