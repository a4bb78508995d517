// Offline runner outputs: trajectory.tum (t x y z qx qy qz qw), trajectory.csv (EuRoC
// state_groundtruth layout), covariance.csv (orientation and position blocks of the IMU error-state
// covariance, for NEES) and timing.csv (one row per frame). ROS-free.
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
};

class TimingWriter {
 public:
  bool open(const std::string& path, std::string* error);
  void write(const FrameTiming& t);

 private:
  std::ofstream f_;
};

}  // namespace mono_msckf
