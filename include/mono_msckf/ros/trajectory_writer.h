// Offline runner outputs: trajectory.tum (t x y z qx qy qz qw), trajectory.csv (EuRoC
// state_groundtruth layout), covariance.csv (orientation and position blocks of the IMU error-state
// covariance, for NEES), timing.csv (one row per frame) and, per initialization, the state handed
// to the filter (initialization.csv) and an initializer's keyframe window (initialization_window.csv).
// ROS-free.
#pragma once

#include <fstream>
#include <string>

#include "mono_msckf/core/estimator.h"

namespace mono_msckf {

class TrajectoryWriter {
 public:
  // Opens the three files in out_dir; false with *error if a file cannot be created.
  bool open(const std::string& out_dir, std::string* error);
  // One line per initialized frame: the IMU/body pose in the world frame, and its covariance
  // (world-frame rotation error, rad^2; position, m^2).
  void write(const ImuState& s, const Mat15& P_imu);
  std::size_t lines() const { return lines_; }

 private:
  std::ofstream tum_, csv_, cov_;
  std::size_t lines_ = 0;
};

struct FrameTiming {
  double t_s = 0.0;
  double frontend_ms = 0.0;  // wall time of Frontend::process (image decoding excluded)
  double backend_ms = 0.0;   // wall time of Estimator::addFeatures + the addImu calls since the last frame
  FrontendTimings fe;
  BackendTimings be;
  int features = 0;
  int features_used = 0;
  bool initialized = false;
  double max_displacement_px = -1.0;  // largest tracked-feature motion from the previous frame
  bool zupt = false;                  // a zero-velocity update was applied
  int slam_features = 0;              // landmarks in the state after the frame
  int slam_updates = 0;               // landmark observations used in the frame's update
};

class TimingWriter {
 public:
  bool open(const std::string& path, std::string* error);
  void write(const FrameTiming& t);

 private:
  std::ofstream f_;
};

// initialization.csv: one row per initialization (a reset and a new start add one): time, method
// (still / motion), the handed-over IMU state and its full 15x15 error-state covariance, row-major,
// [dtheta (world), dv, dp, dbg, dba]. initialization_window.csv: a start from motion's keyframe
// states (init = the row index in initialization.csv), for its metric scale against the truth.
class InitializationWriter {
 public:
  bool open(const std::string& out_dir, std::string* error);
  void write(const EstimatorOutput& just_initialized);

 private:
  std::ofstream init_, window_;
  int count_ = 0;
};

}  // namespace mono_msckf
