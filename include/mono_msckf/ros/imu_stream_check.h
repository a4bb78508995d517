// The checks both nodelets run on every IMU sample before the core sees it: finite values, stamps
// in order, a jump back (a bag looped or restarted), gaps of missing samples. It decides and words
// the log line; the nodelet logs it and acts (drop, or reset its core object). ROS-free.
#pragma once

#include <cstddef>
#include <string>

#include "mono_msckf/core/imu/imu_types.h"
#include "mono_msckf/ros/time_guard.h"

namespace mono_msckf {

class ImuStreamCheck {
 public:
  enum class Action {
    kUse,       // pass it on (message may report a gap before it)
    kDrop,      // non-finite or out of order: counted as dropped
    kJumpBack,  // the stream restarted: reset, then check the sample again
  };
  struct Result {
    Action action = Action::kUse;
    std::string message;  // empty when there is nothing to log
  };

  void setJumpBack(double s) { time_.setJumpBack(s); }
  void setRate(double rate_hz) { rate_hz_ = rate_hz; }
  Result check(const ImuSample& s);
  void reset() { time_.reset(); }
  // A sample the caller dropped for its own reason (e.g. the core refused it).
  void countDropped() { ++dropped_; }

  const TimeGuard& time() const { return time_; }
  std::size_t dropped() const { return dropped_; }
  std::size_t missing() const { return missing_; }

 private:
  TimeGuard time_;
  double rate_hz_ = 200.0;
  std::size_t dropped_ = 0;
  std::size_t missing_ = 0;
};

}  // namespace mono_msckf
