#include "mono_msckf/ros/adapter_options.h"

namespace mono_msckf {

const OptionList<AdapterOptions>& adapterOptionList() {
  using O = AdapterOptions;
  using checks::any;
  using checks::atLeast;
  using checks::positive;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("world_frame", &O::world_frame, checks::nonEmpty(), "",
          "odom / tf parent frame (gravity-aligned, z up)")
        .add("imu_frame", &O::imu_frame, checks::nonEmpty(), "",
             "body frame: odom child_frame_id, twist is expressed in it (REP-105)")
        .add("camera_frame", &O::camera_frame, checks::nonEmpty(), "",
             "camera optical frame (z forward, x right, y down)")
        .add("publish_tf", &O::publish_tf, any<bool>(), "", "world->imu and imu->camera on /tf")
        .add("publish_imu_rate_odom", &O::publish_imu_rate_odom, any<bool>(), "",
             "also publish odom_imu_rate at every IMU sample (propagated state)")
        .add("max_path_length", &O::max_path_length, atLeast(1), "poses", "poses kept in `path` (oldest dropped)")
        .add("imu_queue_size", &O::imu_queue_size, atLeast(100), "messages",
             "IMU subscriber queue (5 s at 200 Hz: nothing lost at 5x play); IMU must never be dropped")
        .add("image_queue_size", &O::image_queue_size, atLeast(1), "images", "image subscriber queue")
        .add("features_queue_size", &O::features_queue_size, atLeast(1), "frames", "features subscriber queue")
        .add("time_jump_reset_s", &O::time_jump_reset_s, positive<double>(), "s",
             "a timestamp this far behind the newest may be a jump back (bag looped)")
        .add("time_jump_ahead_s", &O::time_jump_ahead_s, positive<double>(), "s",
             "a timestamp this far ahead of the newest may be a jump ahead (outage)")
        .add("time_jump_confirm", &O::time_jump_confirm, checks::within(1, 50), "messages",
             "messages continuing such a stamp that confirm the jump (reset); else it is a lone wild stamp, dropped")
        .add("imu_inbox_capacity", &O::imu_inbox_capacity, atLeast(100), "samples",
             "IMU samples waiting for a busy nodelet, at most; the oldest dropped with a counted warning")
        .add("diagnostics_period_s", &O::diagnostics_period_s, positive<double>(), "s",
             "diagnostics period (wall clock)")
        .add("calibration_dir", &O::calibration_dir, any<std::string>(), "",
             "msckf/write_calibration and shutdown write calibration_camchain.yaml + calibration_sensor.yaml here "
             "(\"\": $ROS_HOME or ~/.ros)")
        .add("test_throw_at_image", &O::test_throw_at_image, atLeast(0), "count",
             "test hook: the image nodelet throws on its N-th image (0: off)")
        .rule("imu_frame != world_frame", [](const O& o) {
          return o.imu_frame != o.world_frame ? std::string() : "imu_frame must differ from world_frame";
        })
        .rule("camera_frame differs from imu_frame and world_frame", [](const O& o) {
          return o.camera_frame != o.imu_frame && o.camera_frame != o.world_frame
                     ? std::string()
                     : "camera_frame must differ from the other frames";
        });
    return l;
  }();
  return list;
}

std::string AdapterOptions::validate() const { return adapterOptionList().errorText(*this, "ros/"); }

void readAdapterOptions(ParamReader* reader, AdapterOptions* out) {
  AdapterOptions o = *out;
  const OptionList<AdapterOptions>& list = adapterOptionList();
  list.read(reader, "ros", &o);
  for (const auto& m : list.errors(o, "ros/"))
    reader->failRaw("invalid parameter: " + m + " (in " + reader->source().describe() + ")");
  *out = o;
}

}  // namespace mono_msckf
