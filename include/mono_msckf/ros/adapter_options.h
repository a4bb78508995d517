// Options of the ROS adapters themselves (frames, queues, what to publish, how to treat time jumps).
// Read from the same configuration as the algorithm options, under the "ros/" prefix.
#pragma once

#include <string>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/config/param_source.h"
#include "mono_msckf/ros/time_guard.h"

namespace mono_msckf {

struct AdapterOptions {
  std::string world_frame = "world";   // tf/odom parent frame (REP-105 'odom'-like, gravity-aligned, z up)
  std::string imu_frame = "imu";       // body frame: odom child_frame_id
  std::string camera_frame = "cam0";   // camera optical frame (z forward, x right, y down; REP-103 optical)
  bool publish_tf = true;              // world->imu and imu->camera on /tf
  bool publish_imu_rate_odom = false;  // also publish odom_imu_rate at every IMU sample (propagated state)
  int max_path_length = 20000;         // poses kept in `path` (oldest dropped) [poses]
  int imu_queue_size = 1000;           // subscriber queue [messages]: 5 s at 200 Hz, enough for 5x play
  int image_queue_size = 20;           // subscriber queue [images]
  int features_queue_size = 50;        // subscriber queue [feature frames]
  double time_jump_reset_s = 0.5;      // a timestamp this far behind the newest one may be a jump back [s]
  double time_jump_ahead_s = 1.0;      // a timestamp this far ahead of the newest one may be a jump ahead [s]
  int time_jump_confirm = 3;           // messages after such a stamp that confirm the jump (else it is dropped)
  int imu_inbox_capacity = 4000;       // IMU samples waiting for a busy nodelet, at most (oldest dropped) [samples]
  double diagnostics_period_s = 1.0;   // diagnostics publishing period [s]
  std::string calibration_dir;         // the estimated calibration goes here ("": $ROS_HOME or ~/.ros)
  // Test hook (0 = off): the image nodelet throws inside the front-end call on its N-th image, so
  // that a test can show the exception is caught and the pipeline goes on.
  int test_throw_at_image = 0;

  std::string validate() const;  // every bad value, one per line; empty when valid
  TimeGuardOptions timeGuard() const { return {time_jump_reset_s, time_jump_ahead_s, time_jump_confirm}; }
};

// Every key under ros/ (config/option_list.h); the defaults are the initializers above.
const OptionList<AdapterOptions>& adapterOptionList();

// Reads every ros/ key (all optional, defaults above), then validates; errors go to the reader.
void readAdapterOptions(ParamReader* reader, AdapterOptions* out);

}  // namespace mono_msckf
