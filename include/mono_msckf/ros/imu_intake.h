// The IMU path into a consumer, the same for both nodelets and the offline runner: samples go into
// an inbox (imu_inbox.h: any thread, short lock, bounded) and whoever holds the consumer's main
// mutex drains it through the stream checks (imu_stream_check.h), handing each released sample to
// the consumer's handler (feed it, drop it, or reset and feed). ROS-free.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "mono_msckf/ros/imu_inbox.h"
#include "mono_msckf/ros/imu_stream_check.h"

namespace mono_msckf {

class ImuIntake {
 public:
  using Handler = std::function<void(const ImuStreamCheck::Result&)>;

  void configure(std::size_t inbox_capacity, const TimeGuardOptions& time, double rate_hz);
  // Any thread.
  void push(const ImuSample& s) { inbox_.push(s); }
  bool waiting() { return !inbox_.empty(); }
  // Checks every waiting sample, oldest first, and calls handle for each one the checks release.
  // Returns the samples the full inbox dropped since the last drain (the caller logs them;
  // overflowTotal() counts them all). Not re-entrant: handle must not drain.
  std::size_t drain(const Handler& handle);

  const ImuStreamCheck& check() const { return check_; }
  // A sample the handler dropped for its own reason (e.g. the core refused it).
  void countDropped() { check_.countDropped(); }
  std::size_t overflowTotal() const { return overflow_total_; }

 private:
  ImuInbox inbox_;
  ImuStreamCheck check_;
  std::vector<ImuSample> batch_;
  std::vector<ImuStreamCheck::Result> checked_;
  std::size_t overflow_total_ = 0;
};

}  // namespace mono_msckf
