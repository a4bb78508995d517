#include "mono_msckf/ros/adapter_options.h"

#include <cmath>

namespace mono_msckf {

std::string AdapterOptions::validate() const {
  if (world_frame.empty()) return "ros/world_frame must not be empty";
  if (imu_frame.empty() || imu_frame == world_frame) return "ros/imu_frame must be non-empty and differ from ros/world_frame";
  if (camera_frame.empty() || camera_frame == imu_frame || camera_frame == world_frame)
    return "ros/camera_frame must be non-empty and differ from the other frames";
  if (max_path_length < 1) return "ros/max_path_length must be >= 1";
  if (imu_queue_size < 100) return "ros/imu_queue_size must be >= 100 (IMU must never be dropped)";
  if (image_queue_size < 1) return "ros/image_queue_size must be >= 1";
  if (features_queue_size < 1) return "ros/features_queue_size must be >= 1";
  if (!(max_imu_wait_s > 0.0 && max_imu_wait_s <= 10.0)) return "ros/max_imu_wait_s must be in (0, 10] s";
  if (!(time_jump_reset_s > 0.0 && std::isfinite(time_jump_reset_s))) return "ros/time_jump_reset_s must be > 0 s";
  if (!(time_jump_ahead_s > 0.0 && std::isfinite(time_jump_ahead_s))) return "ros/time_jump_ahead_s must be > 0 s";
  if (time_jump_confirm < 1 || time_jump_confirm > 50) return "ros/time_jump_confirm must be in [1, 50] messages";
  if (imu_inbox_capacity < 100) return "ros/imu_inbox_capacity must be >= 100 samples";
  if (test_throw_at_image < 0) return "ros/test_throw_at_image must be >= 0 (0: off)";
  if (!(diagnostics_period_s > 0.0 && std::isfinite(diagnostics_period_s))) return "ros/diagnostics_period_s must be > 0 s";
  return "";
}

void readAdapterOptions(ParamReader* reader, AdapterOptions* out) {
  AdapterOptions o = *out;
  reader->optional("ros/world_frame", &o.world_frame);
  reader->optional("ros/imu_frame", &o.imu_frame);
  reader->optional("ros/camera_frame", &o.camera_frame);
  reader->optional("ros/publish_tf", &o.publish_tf);
  reader->optional("ros/publish_imu_rate_odom", &o.publish_imu_rate_odom);
  reader->optional("ros/max_path_length", &o.max_path_length);
  reader->optional("ros/imu_queue_size", &o.imu_queue_size);
  reader->optional("ros/image_queue_size", &o.image_queue_size);
  reader->optional("ros/features_queue_size", &o.features_queue_size);
  reader->optional("ros/max_imu_wait_s", &o.max_imu_wait_s);
  reader->optional("ros/time_jump_reset_s", &o.time_jump_reset_s);
  reader->optional("ros/time_jump_ahead_s", &o.time_jump_ahead_s);
  reader->optional("ros/time_jump_confirm", &o.time_jump_confirm);
  reader->optional("ros/imu_inbox_capacity", &o.imu_inbox_capacity);
  reader->optional("ros/diagnostics_period_s", &o.diagnostics_period_s);
  reader->optional("ros/calibration_dir", &o.calibration_dir);
  reader->optional("ros/test_throw_at_image", &o.test_throw_at_image);
  const std::string v = o.validate();
  if (!v.empty()) reader->failRaw("invalid parameter: " + v + " (in " + reader->source().describe() + ")");
  *out = o;
}

}  // namespace mono_msckf
