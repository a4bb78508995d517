// Camera and IMU calibration files -> core structs. Two camera formats, each with one explicit key so
// that the direction of the extrinsic transform can never be guessed wrong:
//  * EuRoC sensor.yaml: T_BS = camera (sensor) -> body, i.e. p_in_b = T_BS * p_in_c;
//  * Kalibr camchain:   T_cam_imu = IMU -> camera, i.e. p_in_c = T_cam_imu * p_in_imu
//    (the body frame is the IMU frame).
// Both end in Extrinsics {q_b_c, p_c_in_b} (core/types/extrinsics.h). calibration_writer.h writes both.
// One reader (readCameraCalibration) serves both files and the config's camera/ block (YAML file or
// ROS parameters): the same keys, checks and messages wherever a calibration comes from.
#pragma once

#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/config/param_source.h"
#include "mono_msckf/core/imu/imu_types.h"
#include "mono_msckf/core/types/extrinsics.h"

namespace mono_msckf {

struct CameraCalibration {
  std::string camera_model = "pinhole";  // only pinhole projection is supported
  DistortionModel distortion_model = DistortionModel::kRadTan;
  Eigen::Vector4d intrinsics = Eigen::Vector4d(458.654, 457.296, 367.215, 248.375);  // fx fy cx cy, px
  Eigen::Vector4d distortion = Eigen::Vector4d::Zero();
  int width_px = 752;
  int height_px = 480;
  double rate_hz = 20.0;      // 0 when the file does not state it (Kalibr camchains do not)
  Extrinsics extrinsics;      // camera -> body: q_b_c, p_c_in_b

  CameraModel cameraModel() const {
    return CameraModel(distortion_model, intrinsics, distortion, width_px, height_px);
  }
  std::string validate() const;
  void print(std::ostream& os) const;
};

// Homogeneous 4x4 transform (row-major 16 numbers) -> rotation and translation, checking that the
// rotation is orthonormal (to 1e-3, then re-orthonormalized) and the last row is [0 0 0 1].
bool transformFromRowMajor(const std::vector<double>& T16, Mat3* R, Vec3* t, std::string* error);

// The one table of distortion-model names every reader accepts (EuRoC, Kalibr, ROS camera_info /
// OpenCV), and the lookup in it.
const std::vector<std::pair<std::string, DistortionModel>>& distortionModelNames();
bool parseDistortionModel(const std::string& name, DistortionModel* model);

// The two directions of the camera-IMU transform, each in one place: EuRoC's T_BS (camera -> body)
// as it is, Kalibr's T_cam_imu (body -> camera) inverted.
Extrinsics extrinsicsFromTBS(const Mat3& R_b_c, const Vec3& p_c_in_b);
Extrinsics extrinsicsFromTCamImu(const Mat3& R_c_b, const Vec3& p_b_in_c);

// What differs between the layouts a camera calibration comes in.
struct CameraLayout {
  std::string distortion_key = "distortion_coefficients";  // Kalibr: distortion_coeffs
  // The accepted extrinsic keys, T_BS (camera -> body) and/or T_cam_imu (body -> camera); exactly
  // one must be given, so that the direction is never guessed.
  std::vector<std::string> extrinsic_keys = {"T_BS"};
  bool camera_model_required = true;  // the config's camera_model is optional (pinhole)
  bool rate_required = false;         // EuRoC files may omit it (0 then), Kalibr's have none
};
CameraLayout eurocCameraLayout();    // sensor.yaml
CameraLayout kalibrCameraLayout();   // a camchain's camN block
CameraLayout configCameraLayout();   // the config's camera/ block: T_BS or T_cam_imu, rate required

// Reads one camera's calibration from the keys under `prefix` ("" for a whole sensor.yaml, "cam0",
// "camera"); every problem goes into the reader, naming its key. *out keeps what was not read.
void readCameraCalibration(ParamReader* r, const std::string& prefix, const CameraLayout& layout,
                           CameraCalibration* out);

// EuRoC ASL camera sensor.yaml (cam0/sensor.yaml): T_BS {rows, cols, data}, rate_hz, resolution,
// camera_model, intrinsics, distortion_model (radial-tangential | equidistant), distortion_coefficients.
bool loadEurocCameraYaml(const std::string& path, CameraCalibration* out, std::string* error);

// Kalibr camchain (camchain.yaml or camchain-imucam.yaml): camera `camera_name` (e.g. "cam0") with
// T_cam_imu, intrinsics, distortion_coeffs, distortion_model (radtan | equidistant | none), resolution.
bool loadKalibrCamchain(const std::string& path, const std::string& camera_name, CameraCalibration* out,
                        std::string* error);

// IMU noise densities from an EuRoC imu0/sensor.yaml or a Kalibr imu.yaml (top-level keys or under
// "imu0"): gyroscope_noise_density, gyroscope_random_walk, accelerometer_noise_density,
// accelerometer_random_walk; rate from rate_hz or update_rate (rate_hz may be null).
bool loadImuNoiseYaml(const std::string& path, ImuNoise* noise, double* rate_hz, std::string* error);

}  // namespace mono_msckf
