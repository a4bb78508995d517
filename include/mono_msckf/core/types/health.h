// Filter health as the estimator reports it: shared by the filter's monitors and the estimator's
// output, so neither includes the other.
#pragma once

namespace mono_msckf {

// kDegraded (issue 9): the filter still runs but a divergence symptom is present (filter/
// health_monitor.h; health_message names the check and its numbers); persisting, it becomes
// kDiverged. Appended last so that the older values keep their numbers.
enum class Health { kOk, kNotInitialized, kDiverged, kDegraded };

// The divergence monitor's statistics after a frame (filter/health_monitor.h), over its windows.
struct HealthStatistics {
  int gate_features = 0;               // features gate-tested in the window (accepted or not)
  bool gate_judged = false;            //   enough of them to judge the two statistics below
  double gate_reject_fraction = 0.0;   //   fraction the chi-square gate rejected
  double gate_reject_threshold = 0.0;  //     its threshold in force (raised when few features)
  double nis_per_dof = 0.0;            //   their sum r' S^-1 r / sum of rows (expectation 1)
  double nis_threshold = 0.0;          //     its threshold in force
  double pos_std_m = 0.0;              // sqrt(trace) of the position covariance now
  double pos_std_growth_m_s = 0.0;     //   its growth per second over the position window
  bool pos_growth_valid = false;       //   false until the window spans its length
};

}  // namespace mono_msckf
