// Zero-velocity update (ZUPT) while the images show a still scene.
//
// Why: after a static initialization the platform often stays still for a while (the EuRoC
// starts, a robot waiting). With no parallax no feature can be triangulated, so nothing corrects
// the IMU and an unknown accelerometer bias of 0.1 m/s^2 drifts the position by 0.5 m in 3 s.
// A still scene says the velocity is zero: v = 0 is a 3-row measurement H = [0 I 0 ...] on dv,
// with a small noise for the rotor vibration. A chi-square gate refuses it when the filter is
// confident that it moves (a slow pass in front of far walls can look still in the image). But the
// gate can lock itself out: after a long still spell the velocity covariance is tiny, a vibration
// burst moves the estimate by a few cm/s, and with no parallax nothing else brings it back (measured
// on a rendered V1_02 start: refused from then on, 0.16 m of drift before the first visual update).
// So after persist_frames still frames refused in a row the update is applied softened: its noise
// raised just enough for the innovation to pass the gate.
#pragma once

#include "mono_msckf/core/filter/chi2.h"
#include "mono_msckf/core/filter/state.h"
#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/types/feature_frame.h"

namespace mono_msckf {

struct ZeroVelocityOptions {
  bool enabled = true;
  double max_displacement_px = 0.5;   // largest tracked-feature motion between frames to call it still
  int min_tracked_features = 20;      // fewer: the image cannot tell
  double velocity_std_m_s = 0.01;     // measurement noise of v = 0 (vibration, KLT noise)
  double chi2_multiplier = 1.0;       // gate: v' S^-1 v < multiplier * chi2_0.95(3)
  // Still frames refused in a row before a softened update. 3, not 10: on the full-length V1_02
  // render of seed 1 the platform wobbles by millimetres between the still start and take-off, the
  // gate refused the update, and each 10-frame wait let the filter drift on the IMU alone (5 cm in
  // 0.7 s, no parallax for any visual update): ATE 0.0158 m at 10, 0.0115 at 5, 0.0097 at 3,
  // 0.0090 at 2, 0.0092 at 1. The other 11 full-length runs and the 60 s exact and
  // calibration-error renders were unchanged to the last digit; the 8 hard renders went
  // 0.0340 -> 0.0335 m. 3 keeps a single refused frame refused.
  int persist_frames = 3;
};
// Keys (under estimator/zupt_) and checks (config/option_list.h).
const OptionList<ZeroVelocityOptions>& zeroVelocityOptionList();

enum class ZuptResult { kNotStill, kApplied, kRejectedByGate, kFailed, kAppliedSoftened };
const char* toString(ZuptResult r);

// True when the frame shows a still scene by the options' thresholds.
bool frameLooksStill(const FeatureFrame& f, const ZeroVelocityOptions& o);

// Applies v = 0 to the IMU velocity (and, through the covariance, to everything correlated).
// soften: instead of refusing, raise the noise so that v' S^-1 v equals the gate's threshold.
ZuptResult zeroVelocityUpdate(const ZeroVelocityOptions& o, const Chi2Table& chi2, FilterState* s,
                              bool soften = false);

}  // namespace mono_msckf
