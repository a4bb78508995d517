// Orders one sensor stream by its timestamps and tells a lone wild stamp from a real change of
// timeline. ROS-free.
//
// Why confirmation: a single stamp far ahead (a clock glitch, 1000 s in the future) or far behind
// (2 s in the past) looks, on its own, exactly like the first sample of a bag that looped or of a
// sensor that resumed after an outage. Taking it at its word makes every later good sample look out
// of order (the whole stream lost) or resets the filter for nothing. So a stamp that breaks
// continuity is HELD as the start of a candidate timeline; the items after it decide:
//   - the next item continues the old timeline: the held items were wild stamps, dropped;
//   - `confirm` more items continue the held one: the timeline really changed (kJumpBack or
//     kJumpAhead), and the held items are released on it, none lost.
// Continuity: a stamp after the newest one and at most jump_ahead_s after it. A stamp at or before
// the newest one but less than jump_back_s behind it is a duplicate or a small step back: dropped.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <deque>
#include <string>
#include <utility>
#include <vector>

namespace mono_msckf {

struct TimeGuardOptions {
  double jump_back_s = 0.5;   // a stamp this far behind the newest one may be a new timeline [s]
  double jump_ahead_s = 1.0;  // a stamp this far ahead of the newest one may be a new timeline [s]
  int confirm = 3;            // items after a held stamp that make its timeline real
};

template <class T>
class TimeGuard {
 public:
  enum class Verdict {
    kOk,          // in order: use it (lastGap() says how far after the previous one)
    kNonFinite,   // dropped
    kNotIncreasing,  // duplicate or small step back: dropped
    kWildStamp,   // held, then shown to be a lone outlier: dropped
    kJumpBack,    // the first item of a confirmed earlier timeline (bag looped): reset, then use it
    kJumpAhead,   // the first item of a confirmed later timeline (outage): use it after a restart
  };
  struct Released {
    Verdict verdict;
    T item;
    double t_s;
    std::string message;  // empty for kOk without a gap worth a line
  };

  TimeGuard() = default;
  explicit TimeGuard(const TimeGuardOptions& o) : opt_(o) {}
  void setOptions(const TimeGuardOptions& o) { opt_ = o; }

  // Checks one item with stamp t; appends what it releases (zero or more items, oldest first).
  void push(const T& item, double t, std::vector<Released>* out) {
    if (!std::isfinite(t)) {
      out->push_back({Verdict::kNonFinite, item, t, fmt("stamp %.6f is not finite: dropped", t)});
      return;
    }
    if (!has_last_) {
      accept(item, t, Verdict::kOk, "", out);
      return;
    }
    if (continues(last_, t)) {
      for (auto& h : held_)
        out->push_back({Verdict::kWildStamp, std::move(h.first), h.second,
                        fmt("lone stamp %.6f far from the stream (newest %.6f): dropped", h.second, last_)});
      held_.clear();
      accept(item, t, Verdict::kOk, "", out);
      return;
    }
    if (t <= last_ && t >= last_ - opt_.jump_back_s) {
      out->push_back({Verdict::kNotIncreasing, item, t,
                      fmt("stamp %.6f not after the previous one (%.6f): dropped", t, last_)});
      return;
    }
    if (!held_.empty() && continues(held_.back().second, t)) {
      held_.emplace_back(item, t);
      if (static_cast<int>(held_.size()) > opt_.confirm) switchTimeline(out);
      return;
    }
    // Far from the stream and from any held timeline: a new candidate (older held ones were wild).
    for (auto& h : held_)
      out->push_back({Verdict::kWildStamp, std::move(h.first), h.second,
                      fmt("lone stamp %.6f far from the stream (newest %.6f): dropped", h.second, last_)});
    held_.clear();
    held_.emplace_back(item, t);
  }

  // Forgets the stream (after a reset requested from outside); held items are dropped silently.
  void reset() {
    has_last_ = false;
    gap_ = 0.0;
    held_.clear();
  }
  bool hasLast() const { return has_last_; }
  double last() const { return last_; }
  double lastGap() const { return gap_; }  // stamp step before the newest kOk item [s]
  std::size_t held() const { return held_.size(); }
  // Items missing before the newest one for a stream of nominal rate rate_hz (a step longer than
  // 1.5 periods means at least one was lost).
  int missingBefore(double rate_hz) const {
    if (!(rate_hz > 0.0) || gap_ <= 1.5 / rate_hz) return 0;
    return static_cast<int>(std::lround(gap_ * rate_hz)) - 1;
  }

 private:
  bool continues(double newest, double t) const { return t > newest && t - newest <= opt_.jump_ahead_s; }

  void accept(const T& item, double t, Verdict v, const std::string& msg, std::vector<Released>* out) {
    gap_ = has_last_ && v == Verdict::kOk ? t - last_ : 0.0;
    last_ = t;
    has_last_ = true;
    out->push_back({v, item, t, msg});
  }

  void switchTimeline(std::vector<Released>* out) {
    const double from = last_, to = held_.front().second;
    const bool back = to < from;
    const std::string msg =
        back ? fmt("time jumped back from %.6f to %.6f s and stayed there (bag looped or restarted?)", from, to)
             : fmt("time jumped ahead from %.6f to %.6f s and stayed there (an outage of %.3f s)", from, to, to - from);
    std::deque<std::pair<T, double>> held;
    held.swap(held_);
    accept(held.front().first, held.front().second, back ? Verdict::kJumpBack : Verdict::kJumpAhead, msg, out);
    held.pop_front();
    for (auto& h : held) accept(h.first, h.second, Verdict::kOk, "", out);
  }

  static std::string fmt(const char* f, double a, double b = 0.0, double c = 0.0) {
    char buf[200];
    std::snprintf(buf, sizeof(buf), f, a, b, c);
    return buf;
  }

  TimeGuardOptions opt_;
  bool has_last_ = false;
  double last_ = 0.0;
  double gap_ = 0.0;
  std::deque<std::pair<T, double>> held_;
};

}  // namespace mono_msckf
