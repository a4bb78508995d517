#include "mono_msckf/core/filter/health_monitor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace mono_msckf {

const OptionList<HealthMonitorOptions>& healthMonitorOptionList() {
  using O = HealthMonitorOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("monitor_enabled", &O::enabled, checks::any<bool>(), "",
          "run the three divergence-symptom checks: a failing one makes the output degraded, failing ones for "
          "diverged_after_s make it diverged (reset)")
        .add("window_s", &O::window_s, checks::positive<double>(), "s", "sliding window of the gate and NIS statistics")
        .add("min_gate_features", &O::min_gate_features, checks::atLeast(1), "count",
             "gate-tested features in the window for the two thresholds below; fewer: raised by this / n, under a "
             "third: not judged")
        .add("max_gate_reject_fraction", &O::max_gate_reject_fraction, checks::interval(0.0, true, 1.0, true), "",
             "more of the gate-tested features rejected by the chi-square gate: failing")
        .add("max_nis_per_dof", &O::max_nis_per_dof,
             OptionCheck<double>{"> 1 (its expectation is 1)", [](const double& v) { return std::isfinite(v) && v > 1.0; }},
             "", "their NIS r' S^-1 r per row above this: failing")
        .add("pos_growth_window_s", &O::pos_growth_window_s, checks::positive<double>(), "s",
             "window of the position std growth")
        .add("max_pos_std_growth_m_s", &O::max_pos_std_growth_m_s, checks::positive<double>(), "m/s",
             "sqrt(trace P_pos) growing faster than this: failing")
        .add("release_fraction", &O::release_fraction, checks::within(0.0, 1.0), "",
             "a failing check recovers below healthy + this x (threshold - healthy)")
        .add("diverged_after_s", &O::diverged_after_s, checks::atLeast(0.0), "s",
             "failing checks this long (data time): diverged, the caller resets");
    return l;
  }();
  return list;
}

namespace {
constexpr double kHealthyNisPerDof = 1.0;  // expectation of r' S^-1 r / rows for a consistent filter
// Frame times are sums of periods: window edges compare with this slack so that a 1 s window at
// 20 Hz always holds 20 frames, not 20 or 21 depending on rounding.
constexpr double kTimeSlackS = 1e-6;

std::string format(const char* fmt, double a, double b, double c, double d) {
  char buf[192];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c, d);
  return buf;
}
}  // namespace

void HealthMonitor::Check::judge(bool enough_evidence, double value, double threshold, double release) {
  if (!enough_evidence) return;
  if (value > threshold) failing = true;
  else if (value < release) failing = false;
}

HealthMonitor::HealthMonitor(const HealthMonitorOptions& o) : opt_(o) {}

int HealthMonitor::minJudgedFeatures() const { return (opt_.min_gate_features + 2) / 3; }

double HealthMonitor::thresholdScale(int features) const {
  return features >= opt_.min_gate_features ? 1.0 : static_cast<double>(opt_.min_gate_features) / std::max(features, 1);
}

void HealthMonitor::reset() {
  frames_.clear();
  gate_ = nis_ = position_ = Check();
  degraded_ = false;
  degraded_since_s_ = 0.0;
}

HealthStatistics HealthMonitor::statistics() const {
  HealthStatistics st;
  const FrameHealthInput& now = frames_.back();
  int rejected = 0, dof = 0;
  double nis = 0.0;
  for (auto it = frames_.rbegin(); it != frames_.rend() && it->t_s > now.t_s - opt_.window_s + kTimeSlackS; ++it) {
    st.gate_features += it->gate_tested;
    rejected += it->gate_rejected;
    nis += it->gate_nis;
    dof += it->gate_dof;
  }
  if (st.gate_features > 0) st.gate_reject_fraction = static_cast<double>(rejected) / st.gate_features;
  if (dof > 0) st.nis_per_dof = nis / dof;
  st.gate_judged = st.gate_features >= minJudgedFeatures();
  const double k = thresholdScale(st.gate_features);
  st.gate_reject_threshold = k * opt_.max_gate_reject_fraction;
  st.nis_threshold = kHealthyNisPerDof + k * (opt_.max_nis_per_dof - kHealthyNisPerDof);
  st.pos_std_m = now.pos_std_m;
  // frames_.front() is the newest frame at least a full window old, once there is one.
  const FrameHealthInput& then = frames_.front();
  const double dt = now.t_s - then.t_s;
  st.pos_growth_valid = dt >= opt_.pos_growth_window_s - kTimeSlackS;
  if (st.pos_growth_valid) st.pos_std_growth_m_s = (now.pos_std_m - then.pos_std_m) / dt;
  return st;
}

std::string HealthMonitor::describeFailures(const HealthStatistics& st) const {
  const int n = st.gate_features;
  // The thresholds in force: raised when few features were tested.
  char raised_gate[64] = "", raised_nis[64] = "";
  if (st.gate_judged && n < opt_.min_gate_features) {
    std::snprintf(raised_gate, sizeof(raised_gate), ", %.2f with %d features", st.gate_reject_threshold, n);
    std::snprintf(raised_nis, sizeof(raised_nis), ", %.2f with %d features", st.nis_threshold, n);
  }
  const std::string held = st.gate_judged ? "" : " (held: too few features to judge)";
  std::string out;
  auto add = [&out](const std::string& s) { out += (out.empty() ? "" : "; ") + s; };
  if (gate_.failing)
    add(format("chi-square gate rejected %.0f%% of %.0f features in %.1f s (health_max_gate_reject_fraction %.2f",
               100.0 * st.gate_reject_fraction, n, opt_.window_s, opt_.max_gate_reject_fraction) +
        raised_gate + ")" + held);
  if (nis_.failing)
    add(format("feature NIS %.2f per dof over %.0f features in %.1f s (health_max_nis_per_dof %.2f", st.nis_per_dof, n,
               opt_.window_s, opt_.max_nis_per_dof) +
        raised_nis + ")" + held);
  if (position_.failing)
    add(format("position std grows %.3f m/s over %.1f s, now %.3f m (health_max_pos_std_growth_m_s %.3f)",
               st.pos_std_growth_m_s, opt_.pos_growth_window_s, st.pos_std_m, opt_.max_pos_std_growth_m_s));
  return out;
}

Health HealthMonitor::addFrame(const FrameHealthInput& in, std::string* message, HealthStatistics* stats) {
  if (message) message->clear();
  frames_.push_back(in);
  // Keep the newest frame that is at least a full window old: the reference of both windows.
  const double keep_s = std::max(opt_.window_s, opt_.pos_growth_window_s);
  while (frames_.size() > 1 && frames_[1].t_s <= in.t_s - keep_s + kTimeSlackS) frames_.pop_front();
  const HealthStatistics st = statistics();
  if (stats) *stats = st;
  if (!opt_.enabled) return Health::kOk;

  const double r = opt_.release_fraction;
  gate_.judge(st.gate_judged, st.gate_reject_fraction, st.gate_reject_threshold, r * opt_.max_gate_reject_fraction);
  nis_.judge(st.gate_judged, st.nis_per_dof, st.nis_threshold,
             kHealthyNisPerDof + r * (opt_.max_nis_per_dof - kHealthyNisPerDof));
  position_.judge(st.pos_growth_valid, st.pos_std_growth_m_s, opt_.max_pos_std_growth_m_s,
                  r * opt_.max_pos_std_growth_m_s);
  if (!gate_.failing && !nis_.failing && !position_.failing) {
    degraded_ = false;
    return Health::kOk;
  }
  if (!degraded_) {
    degraded_ = true;
    degraded_since_s_ = in.t_s;
  }
  const double for_s = in.t_s - degraded_since_s_;
  const bool diverged = for_s >= opt_.diverged_after_s - kTimeSlackS;
  if (message) {
    *message = format(diverged ? "degraded for %.2f s (health_diverged_after_s %.2f): "
                               : "degraded for %.2f s (diverged after %.2f s): ",
                      for_s, opt_.diverged_after_s, 0.0, 0.0) +
               describeFailures(st);
  }
  return diverged ? Health::kDiverged : Health::kDegraded;
}

}  // namespace mono_msckf
