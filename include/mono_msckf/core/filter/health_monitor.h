// Divergence detection from the filter's own statistics, beyond the per-frame sanity checks of
// health.h (non-finite numbers, bad covariance, speed and bias limits), which only fire once the
// numbers have blown up. Three symptoms of a filter drifting away from its measurements (a wrong
// extrinsic, an IMU scale fault, lost visual constraints) while its numbers still look sane:
//   gate      the chi-square gate rejects a large fraction of the triangulated features;
//   NIS       the features' normalized innovation r' S^-1 r per row is far above its expectation 1:
//             the residuals are larger than the filter's covariance allows;
//   position  the position std grows fast: visual updates no longer constrain it.
// Gate and NIS are judged over all gate-tested features (accepted or not) of a sliding window of
// data time: single frames are too noisy, and the NIS of the ACCEPTED features alone is capped by
// the gate itself (measured: it stayed below 1.3 per dof under every injected fault, and reached
// 1.31 on clean slow motion). The position std growth has its own, longer window.
// A check fails when its statistic exceeds its threshold and keeps failing (hysteresis) until the
// statistic falls back below the release level between the healthy value and the threshold: a
// fault's first burst of rejections, followed by a lull while the filter partly absorbs the
// fault, must not restart the clock. Any failing check makes the frame kDegraded (the filter keeps
// running); failing checks for diverged_after_s of data make it kDiverged (the caller resets).
#pragma once

#include <deque>
#include <string>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/types/health.h"

namespace mono_msckf {

// An MSCKF feature's r' S^-1 r counts at most this times its gate threshold in the NIS evidence.
// A divergence fails most features, each then counts ~4 per row, well past max_nis_per_dof; a bad
// track among hundreds of good ones cannot. Uncapped, the heavy tail of the track errors (a few
// tracks 10-30x the noise) reset filters that were still good to 4-5 mm whenever the noise was
// configured below ~0.25 px on the renders.
constexpr double kFeatureNisCapTimesGate = 3.0;

struct HealthMonitorOptions {
  bool enabled = true;
  double window_s = 1.0;                  // sliding window of the gate and NIS statistics [s]
  int min_gate_features = 30;             // gate-tested features in the window for the two thresholds
                                          //   below as given (see thresholdScale())
  double max_gate_reject_fraction = 0.4;  // rejected by the gate / gate-tested, over the window
  double max_nis_per_dof = 1.5;           // sum r' S^-1 r / sum rows of the gate-tested features, each
                                          //   r' S^-1 r capped (kFeatureNisCapTimesGate; a landmark's at 1x)
  double pos_growth_window_s = 2.0;       // window of the position std growth [s]
  double max_pos_std_growth_m_s = 0.1;    // growth of sqrt(trace P_pos) per second over it [m/s]
  double release_fraction = 0.5;          // a failing check recovers below healthy value + this x
                                          //   (threshold - healthy value); healthy: 0, NIS 1
  double diverged_after_s = 1.5;          // failing checks this long (data time) = diverged [s]
};
// Keys (under estimator/health_) and checks (config/option_list.h).
const OptionList<HealthMonitorOptions>& healthMonitorOptionList();

// What one processed frame contributes.
struct FrameHealthInput {
  double t_s = 0.0;
  int gate_tested = 0;     // features whose gate distance was computed
  int gate_rejected = 0;   //   of which the gate rejected
  double gate_nis = 0.0;   //   sum of their distances r' S^-1 r
  int gate_dof = 0;        //   sum of their rows
  double pos_std_m = 0.0;  // sqrt(trace) of the IMU position covariance after the update
};

class HealthMonitor {
 public:
  explicit HealthMonitor(const HealthMonitorOptions& o);
  void reset();
  // kOk, kDegraded or kDiverged after this frame; *message names the failing checks with their
  // numbers (empty when kOk); *stats receives the window statistics (either may be null).
  Health addFrame(const FrameHealthInput& in, std::string* message, HealthStatistics* stats);

 private:
  // One check with hysteresis: fails above `threshold`, recovers below `release`, holds its state
  // while there is too little evidence to judge.
  struct Check {
    bool failing = false;
    void judge(bool enough_evidence, double value, double threshold, double release);
  };
  HealthStatistics statistics() const;
  // Over fewer than min_gate_features features a window statistic is noisier: the thresholds'
  // excess over the healthy value is multiplied by min_gate_features / n, and below a third of
  // min_gate_features nothing is judged. (A fault that breaks triangulation leaves few features
  // to test, each far off: a fixed evidence floor would hide it.)
  double thresholdScale(int features) const;
  int minJudgedFeatures() const;
  std::string describeFailures(const HealthStatistics& st) const;

  HealthMonitorOptions opt_;
  std::deque<FrameHealthInput> frames_;  // newest last, spanning the longer of the two windows
  Check gate_, nis_, position_;
  bool degraded_ = false;
  double degraded_since_s_ = 0.0;
};

}  // namespace mono_msckf
