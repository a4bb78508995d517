// The whole configuration of one pipeline run: camera and IMU calibration, front-end options and
// back-end options, read from one ParamSource and validated together. The nodelets (ROS parameters)
// and the offline runner (YAML file) both call readPipelineConfig(), so a parameter means the same
// thing, has the same key and is checked the same way everywhere. Every key is documented in
// config/euroc.yaml.
//
// Key layout (all required unless marked optional):
//   camera/...     calibration: distortion_model, intrinsics, distortion_coefficients, resolution,
//                  rate_hz, T_BS (EuRoC, camera->body) or T_cam_imu (Kalibr, body->camera),
//                  timeshift_cam_imu_s (optional); or camera/kalibr_camchain: a Kalibr camchain file
//                  (optional, overrides the values above; relative paths are relative to the config)
//   imu/...        gyroscope_noise_density, gyroscope_random_walk, accelerometer_noise_density,
//                  accelerometer_random_walk, rate_hz
//   frontend/...   FrontendOptions (frontendOptionList(): detector/, klt/, ransac/, orb_gate/, ...)
//   estimator/...  EstimatorOptions (estimatorOptionList())
// frontend/ and estimator/ keys are all optional (a missing one keeps its default); a key their lists
// do not know is an error. docs/parameters.md lists every key with its default, unit and check.
#pragma once

#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "mono_msckf/core/camera/calibration.h"
#include "mono_msckf/core/camera/calibration_writer.h"
#include "mono_msckf/core/config/param_source.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/frontend/frontend.h"

namespace mono_msckf {

class Estimator;          // core/estimator.h: the adapters that run it include it
struct EstimatorOutput;

struct PipelineConfig {
  CameraCalibration camera;
  double timeshift_cam_imu_s = 0.0;  // t_imu = t_cam + timeshift (Kalibr's timeshift_cam_imu)
  double imu_rate_hz = 200.0;
  std::string camera_source;         // where the calibration came from, for the start-up print
  std::string imu_source;
  FrontendOptions frontend;
  EstimatorOptions estimator;        // extrinsics, focal length and IMU noise are filled from the above

  // Copies the calibration into the estimator options (extrinsics, focal length, noise) and
  // validates every part; empty when usable, else one line per problem, each naming its parameter.
  std::string finalizeAndValidate();
  void print(std::ostream& os) const;
};

// Reads every key (see above) into *out; errors (each naming its key) are collected in the reader.
// base_dir resolves a relative camera/kalibr_camchain path ("" = current directory).
void readPipelineConfig(ParamReader* reader, const std::string& base_dir, PipelineConfig* out);

// Convenience for the offline runner and tests: a YAML file -> validated config. False with every
// error (one per line) in *errors. overrides: "section/key=value" (OverrideParamSource), applied on
// top of the file.
bool loadPipelineConfigFile(const std::string& path, PipelineConfig* out, std::string* errors,
                            const std::vector<std::string>& overrides = {});

// An EuRoC ASL folder carries its own calibration: when <root>/mav0/cam0/sensor.yaml and
// <root>/mav0/imu0/sensor.yaml exist, their camera and IMU values replace the config's (filter and
// front-end parameters stay). *applied says what was replaced (empty when nothing was); false on a
// broken sensor file.
bool applyAslCalibration(const std::string& asl_root, PipelineConfig* cfg, std::string* applied, std::string* error);

// The core objects of a run, built from a finalized config. Estimator throws std::invalid_argument
// on invalid options (cannot happen after finalizeAndValidate() returned empty).
std::unique_ptr<Frontend> makeFrontend(const PipelineConfig& cfg);
std::unique_ptr<Estimator> makeEstimator(const PipelineConfig& cfg);

// The calibration a run ended with: the configured camera with the estimated extrinsics and the
// configured timeshift plus the estimated t_d (from an initialized output), and their 1-sigma.
EstimatedCalibration estimatedCalibration(const PipelineConfig& cfg, const EstimatorOutput& out,
                                          const std::string& provenance);
// Writes it into dir as calibration_camchain.yaml (Kalibr) and calibration_sensor.yaml (ASL cam0);
// *summary names the files and how far the extrinsics moved from the configured ones.
bool writeEstimatedCalibration(const std::string& dir, const PipelineConfig& cfg, const EstimatorOutput& out,
                               const std::string& provenance, std::string* summary, std::string* error);

}  // namespace mono_msckf
