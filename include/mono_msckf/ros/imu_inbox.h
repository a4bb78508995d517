// Hand-over of IMU samples from the IMU callback to whoever holds a nodelet's main mutex.
//
// Why: a frame holds the main mutex for milliseconds (front-end: 5-15 ms). If IMU callbacks waited
// for it they would occupy the manager's worker threads, starve the other nodelet's callbacks and let
// ROS subscriber queues overflow, i.e. drop IMU silently at 5x play. Instead the IMU callback pushes
// here (a short lock), then processes only if the main mutex is free (try_lock); otherwise the frame
// thread drains the inbox while it holds the mutex and, after releasing it, once more if a sample
// came in meanwhile (so the last sample of a stream is never left behind). Order is preserved (ROS runs the callbacks of
// one subscription one at a time). Bounded: if the holder stalls (a wedged frame, a debugger), the
// oldest samples go first and are counted, so memory stays bounded and the caller can say so.
#pragma once

#include <cstddef>
#include <mutex>
#include <vector>

#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

class ImuInbox {
 public:
  explicit ImuInbox(std::size_t capacity = 4000) : capacity_(capacity < 1 ? 1 : capacity) {}
  void setCapacity(std::size_t capacity) {
    std::lock_guard<std::mutex> lock(mutex_);
    capacity_ = capacity < 1 ? 1 : capacity;
  }
  void push(const ImuSample& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (samples_.size() >= capacity_) {
      // Erasing the front of a vector is O(n), but only on this overload path; normal use never gets here.
      samples_.erase(samples_.begin());
      ++overflow_;
    }
    samples_.push_back(s);
  }
  // Samples dropped because the inbox was full, since the last call (the caller logs and counts them).
  std::size_t takeOverflow() {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::size_t n = overflow_;
    overflow_ = 0;
    return n;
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
  std::size_t capacity_;
  std::size_t overflow_ = 0;
};

}  // namespace mono_msckf
