// ImuWaitQueue<Frame>: frames that arrived before the IMU covering their time wait here, in arrival
// order, until the IMU catches up. One policy for both halves of the pipeline (issue 12): the image
// nodelet holds images for the gyro prediction, the estimator holds feature frames for propagation.
//
// A frame leaves the queue, oldest first, as
//   - kCovered: the IMU covers it (the caller's predicate: its IMU time may move with the time offset);
//   - kWaitedTooLong: the newest frame is more than max_wait_s (frame time) newer, i.e. the IMU has
//     been late or gone for that long;
//   - kOverflow: the queue holds more than capacity frames (e.g. frames of a timeline the IMU has
//     left: a bag loop while the images lag behind).
// What an uncovered frame means is the caller's: the front-end tracks one that waited too long without
// the gyro prediction and drops an overflow, the filter cannot propagate to either and drops them.
// Frames never overtake each other.
// Keys: estimator/max_pending_frames (capacity), estimator/max_frame_imu_wait_s (max_wait_s).
#pragma once

#include <cstddef>
#include <deque>
#include <utility>

namespace mono_msckf {

enum class ImuWaitRelease { kCovered, kWaitedTooLong, kOverflow };

template <typename Frame>
class ImuWaitQueue {
 public:
  ImuWaitQueue(std::size_t capacity, double max_wait_s) : capacity_(capacity), max_wait_s_(max_wait_s) {}

  // t_s: the frame's time, by which the wait is measured.
  void push(Frame frame, double t_s) { queue_.push_back({std::move(frame), t_s}); }

  // Hands out every frame that may leave, in order, as on_release(Frame&&, ImuWaitRelease); stops at
  // the first frame that must still wait. is_covered(const Frame&): the IMU reaches its time.
  // Both may clear the queue (a restart; is_covered must then not read its argument afterwards);
  // on_release sees the queue without the frame it was given.
  template <typename IsCovered, typename OnRelease>
  void release(IsCovered&& is_covered, OnRelease&& on_release) {
    while (!queue_.empty()) {
      const bool covered = is_covered(static_cast<const Frame&>(queue_.front().frame));
      if (queue_.empty()) return;
      ImuWaitRelease why = ImuWaitRelease::kCovered;
      if (!covered) {
        if (queue_.size() > capacity_)
          why = ImuWaitRelease::kOverflow;
        else if (queue_.back().t_s - queue_.front().t_s > max_wait_s_)
          why = ImuWaitRelease::kWaitedTooLong;
        else
          return;
      }
      Frame f = std::move(queue_.front().frame);
      queue_.pop_front();
      on_release(std::move(f), why);
    }
  }

  bool empty() const { return queue_.empty(); }
  std::size_t size() const { return queue_.size(); }
  void clear() { queue_.clear(); }

 private:
  struct Entry {
    Frame frame;
    double t_s;
  };
  std::size_t capacity_;
  double max_wait_s_;
  std::deque<Entry> queue_;
};

}  // namespace mono_msckf
