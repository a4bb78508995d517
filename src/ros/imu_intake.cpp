#include "mono_msckf/ros/imu_intake.h"

namespace mono_msckf {

void ImuIntake::configure(std::size_t inbox_capacity, const TimeGuardOptions& time, double rate_hz) {
  inbox_.setCapacity(inbox_capacity);
  check_.setTimeOptions(time);
  check_.setRate(rate_hz);
}

std::size_t ImuIntake::drain(const Handler& handle) {
  inbox_.drain(&batch_);
  const std::size_t lost = inbox_.takeOverflow();
  overflow_total_ += lost;
  for (const ImuSample& s : batch_) {
    checked_.clear();
    check_.push(s, &checked_);
    for (const ImuStreamCheck::Result& r : checked_) handle(r);
  }
  return lost;
}

}  // namespace mono_msckf
