// The stamp checks of a frame stream (images in the image processor, feature messages in the
// filter), the same for both nodelets: a TimeGuard (time_guard.h) plus what a frame stream needs
// beside it: whether a jump back was already answered by the IMU stream's restart (the IMU usually
// shows the same jump first), and the frames missing before an in-order one. It decides and words
// the log line; the caller logs it and acts. ROS-free.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "mono_msckf/ros/time_guard.h"

namespace mono_msckf {

template <class T>
class FrameStampCheck {
 public:
  enum class Action {
    kUse,              // pass it on (message, when not empty: a jump ahead, i.e. an outage; missing > 0: a gap)
    kDrop,             // non-finite, out of order or a lone wild stamp
    kRestart,          // time jumped back and the IMU stream has not restarted: restart, then pass it on
    kAfterImuRestart,  // time jumped back as the IMU stream did (which restarted the consumer): pass it on
  };
  struct Result {
    Action action = Action::kUse;
    T item;
    double t_s = 0.0;
    std::string message;
    int missing = 0;     // frames missing just before this one (for a stream of the given rate)
    double gap_s = 0.0;  // the stamp step before it when missing > 0 [s]
  };

  void setTimeOptions(const TimeGuardOptions& o) { time_.setOptions(o); }
  // Checks one item; appends what it releases, oldest first. imu_restarts: the IMU stream's
  // restarts so far (ImuStreamCheck::restarts()); rate_hz: the stream's nominal rate.
  void push(const T& item, double t_s, std::size_t imu_restarts, double rate_hz, std::vector<Result>* out) {
    released_.clear();
    time_.push(item, t_s, &released_);
    using V = typename TimeGuard<T>::Verdict;
    for (auto& r : released_) {
      Result o;
      o.item = std::move(r.item);
      o.t_s = r.t_s;
      o.message = std::move(r.message);
      switch (r.verdict) {
        case V::kJumpBack:
          o.action = imu_restarts == imu_restarts_seen_ ? Action::kRestart : Action::kAfterImuRestart;
          imu_restarts_seen_ = imu_restarts;
          break;
        case V::kJumpAhead:
          imu_restarts_seen_ = imu_restarts;
          break;
        case V::kNotIncreasing:
        case V::kNonFinite:
        case V::kWildStamp:
          o.action = Action::kDrop;
          break;
        case V::kOk: {
          const int missing = time_.missingBefore(rate_hz);
          if (missing > 0 && r.t_s == time_.last()) {
            o.missing = missing;
            o.gap_s = time_.lastGap();
            missing_ += static_cast<std::size_t>(missing);
          }
          break;
        }
      }
      out->push_back(std::move(o));
    }
  }
  std::size_t missing() const { return missing_; }  // in total

 private:
  TimeGuard<T> time_;
  std::vector<typename TimeGuard<T>::Released> released_;
  std::size_t imu_restarts_seen_ = 0;  // IMU timeline restarts already answered for this stream
  std::size_t missing_ = 0;
};

}  // namespace mono_msckf
