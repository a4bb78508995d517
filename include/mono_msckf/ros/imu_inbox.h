// Hand-over of IMU samples from the IMU callback to whoever holds a nodelet's main mutex.
//
// Why: a frame holds the main mutex for milliseconds (front-end: 5-15 ms). If IMU callbacks waited
// for it they would occupy the manager's worker threads, starve the other nodelet's callbacks and let
// ROS subscriber queues overflow, i.e. drop IMU silently at 5x play. Instead the IMU callback pushes
// here (a short lock), then processes only if the main mutex is free (try_lock); otherwise the frame
// thread drains the inbox while it holds the mutex and, after releasing it, once more if a sample
// came in meanwhile (so the last sample of a stream is never left behind). Order is preserved (ROS runs the callbacks of
// one subscription one at a time).
#pragma once

#include <mutex>
#include <vector>

#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

class ImuInbox {
 public:
  void push(const ImuSample& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    samples_.push_back(s);
  }
  bool empty() {
    std::lock_guard<std::mutex> lock(mutex_);
    return samples_.empty();
  }
  // Moves every waiting sample to *out (cleared first), oldest first.
  void drain(std::vector<ImuSample>* out) {
    out->clear();
    std::lock_guard<std::mutex> lock(mutex_);
    out->swap(samples_);
  }

 private:
  std::mutex mutex_;
  std::vector<ImuSample> samples_;
};

}  // namespace mono_msckf
