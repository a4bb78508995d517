#include "mono_msckf/ros/imu_stream_check.h"

#include <cstdio>

namespace mono_msckf {

namespace {
std::string format(const char* fmt, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c, d);
  return buf;
}
}  // namespace

ImuStreamCheck::Result ImuStreamCheck::check(const ImuSample& s) {
  Result r;
  if (!s.allFinite()) {
    ++dropped_;
    r.action = Action::kDrop;
    r.message = format("IMU message at %.6f has NaN/Inf values: dropped (%.0f so far)", s.t_s,
                       static_cast<double>(dropped_));
    return r;
  }
  switch (time_.check(s.t_s)) {
    case TimeGuard::Verdict::kJumpBack:
      r.action = Action::kJumpBack;
      r.message = format("IMU time jumped back from %.6f to %.6f s (bag looped or restarted?)", time_.last(), s.t_s);
      return r;
    case TimeGuard::Verdict::kNotIncreasing:
    case TimeGuard::Verdict::kNonFinite:
      ++dropped_;
      r.action = Action::kDrop;
      r.message = format("IMU stamp %.6f not after the previous one (%.6f): dropped", s.t_s, time_.last());
      return r;
    case TimeGuard::Verdict::kOk:
      break;
  }
  const int missing = time_.missingBefore(rate_hz_);
  if (missing > 0) {
    missing_ += static_cast<std::size_t>(missing);
    r.message = format("IMU gap of %.3f s before %.6f (%.0f samples missing, %.0f in total)", time_.lastGap(), s.t_s,
                       missing, static_cast<double>(missing_));
  }
  return r;
}

}  // namespace mono_msckf
