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

void ImuStreamCheck::push(const ImuSample& s, std::vector<Result>* out) {
  using V = TimeGuard<ImuSample>::Verdict;
  if (!s.allFinite()) {
    ++dropped_;
    out->push_back({Action::kDrop, s,
                    format("IMU message at %.6f has NaN/Inf values: dropped (%.0f so far)", s.t_s,
                           static_cast<double>(dropped_))});
    return;
  }
  released_.clear();
  time_.push(s, s.t_s, &released_);
  for (auto& r : released_) {
    Result res;
    res.sample = r.item;
    switch (r.verdict) {
      case V::kNonFinite:
      case V::kNotIncreasing:
        ++dropped_;
        res.action = Action::kDrop;
        res.message = "IMU " + r.message;
        break;
      case V::kWildStamp:
        ++dropped_;
        ++wild_;
        res.action = Action::kDrop;
        res.message = "IMU " + r.message;
        break;
      case V::kJumpBack:
      case V::kJumpAhead:
        ++restarts_;
        res.action = Action::kRestart;
        res.message = "IMU " + r.message;
        break;
      case V::kOk: {
        res.action = Action::kUse;
        const int missing = time_.missingBefore(rate_hz_);
        if (missing > 0 && r.t_s == time_.last()) {
          missing_ += static_cast<std::size_t>(missing);
          res.message = format("IMU gap of %.3f s before %.6f (%.0f samples missing, %.0f in total)", time_.lastGap(),
                               r.t_s, missing, static_cast<double>(missing_));
        }
        break;
      }
    }
    out->push_back(std::move(res));
  }
}

}  // namespace mono_msckf
