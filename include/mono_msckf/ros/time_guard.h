// Classifies each incoming timestamp of one stream: in order, a duplicate / small step back (drop),
// a jump back (a bag looped or was restarted: reset), or a gap of missing frames (log). ROS-free.
#pragma once

#include <cmath>
#include <limits>

namespace mono_msckf {

class TimeGuard {
 public:
  enum class Verdict { kOk, kNonFinite, kNotIncreasing, kJumpBack };

  // jump_back_s: a stamp this far behind the newest one counts as a jump back.
  explicit TimeGuard(double jump_back_s = 0.5) : jump_back_s_(jump_back_s) {}
  void setJumpBack(double s) { jump_back_s_ = s; }

  // Checks t against the newest accepted stamp; accepts it (becomes the newest) when kOk.
  Verdict check(double t) {
    if (!std::isfinite(t)) return Verdict::kNonFinite;
    if (has_last_) {
      if (t < last_ - jump_back_s_) return Verdict::kJumpBack;
      if (t <= last_) return Verdict::kNotIncreasing;
    }
    gap_ = has_last_ ? t - last_ : 0.0;
    last_ = t;
    has_last_ = true;
    return Verdict::kOk;
  }
  // Frames missing before the stamp just accepted, for a stream of nominal rate rate_hz
  // (a gap longer than 1.5 periods means at least one frame was dropped).
  int missingBefore(double rate_hz) const {
    if (!(rate_hz > 0.0) || gap_ <= 1.5 / rate_hz) return 0;
    return static_cast<int>(std::lround(gap_ * rate_hz)) - 1;
  }
  void reset() {
    has_last_ = false;
    gap_ = 0.0;
  }
  bool hasLast() const { return has_last_; }
  double last() const { return last_; }
  double lastGap() const { return gap_; }

 private:
  double jump_back_s_;
  bool has_last_ = false;
  double last_ = 0.0;
  double gap_ = 0.0;
};

}  // namespace mono_msckf
