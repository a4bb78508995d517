// The checks every IMU sample passes before the core sees it, shared by both nodelets and the
// offline runner: finite values, stamps in order, lone wild stamps (dropped, the stream kept),
// a confirmed jump of the timeline (a bag looped or restarted, an outage), gaps of missing samples.
// It decides and words the log line; the caller logs it and acts (feed, drop, or reset its core
// object before feeding). ROS-free.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "mono_msckf/core/imu/imu_types.h"
#include "mono_msckf/ros/time_guard.h"

namespace mono_msckf {

class ImuStreamCheck {
 public:
  enum class Action {
    kUse,      // pass it on (message may report a gap before it)
    kDrop,     // non-finite, out of order or a wild stamp: counted as dropped
    kRestart,  // the timeline changed: reset the consumer, then pass this sample on
  };
  struct Result {
    Action action = Action::kUse;
    ImuSample sample;
    std::string message;  // empty when there is nothing to log
  };

  void setTimeOptions(const TimeGuardOptions& o) { time_.setOptions(o); }
  void setRate(double rate_hz) { rate_hz_ = rate_hz; }
  // Checks one sample; appends what it releases, oldest first (a held sample is released late).
  void push(const ImuSample& s, std::vector<Result>* out);
  void reset() { time_.reset(); }
  // A sample the caller dropped for its own reason (e.g. the core refused it).
  void countDropped() { ++dropped_; }

  double lastStamp() const { return time_.last(); }
  bool hasStamp() const { return time_.hasLast(); }
  std::size_t dropped() const { return dropped_; }
  std::size_t missing() const { return missing_; }
  std::size_t wild() const { return wild_; }
  std::size_t restarts() const { return restarts_; }

 private:
  TimeGuard<ImuSample> time_;
  std::vector<TimeGuard<ImuSample>::Released> released_;
  double rate_hz_ = 200.0;
  std::size_t dropped_ = 0, missing_ = 0, wild_ = 0, restarts_ = 0;
};

}  // namespace mono_msckf
