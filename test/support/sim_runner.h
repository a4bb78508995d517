// Runs the Estimator on a simulated sequence, initialized from (optionally perturbed) ground truth,
// and measures errors and NEES against the truth.
#pragma once

#include <string>
#include <vector>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "support/feature_sim.h"

namespace mono_msckf {
namespace test {

// Filter options matching the simulator (same noise densities, focal length, pixel noise, extrinsics).
EstimatorOptions defaultSimEstimatorOptions(const FeatureSimOptions& so);

struct SimRunResult {
  int frames = 0;
  bool diverged = false;
  std::string message;
  double final_pos_err_m = 0.0, max_pos_err_m = 0.0, rms_pos_err_m = 0.0;
  double final_yaw_err_deg = 0.0, final_rot_err_deg = 0.0;
  double path_length_m = 0.0;
  double mean_nees_rot = 0.0, mean_nees_pos = 0.0;    // averaged over frames
  std::vector<double> nees_rot, nees_pos;             // per frame
  double mean_features_used = 0.0;
  double mean_candidates = 0.0, mean_rejected_tri = 0.0, mean_rejected_parallax = 0.0, mean_rejected_gate = 0.0;
  double mean_total_ms = 0.0;
  double final_time_offset_s = 0.0, final_time_offset_std_s = 0.0;   // t_d estimate at the end
  std::vector<double> time_offset_s;                                   // per frame
  int time_offset_resets = 0;                                          // implausible t_d reset
  std::vector<double> pixel_noise_px;                                  // image noise in use, per frame
  Eigen::Matrix<double, 8, 1> final_camera_parameters = Eigen::Matrix<double, 8, 1>::Zero();  // at the end
  Eigen::Matrix<double, 8, 1> final_camera_parameters_std = Eigen::Matrix<double, 8, 1>::Zero();
  int intrinsics_resets = 0;
  Extrinsics final_extrinsics;
  Eigen::Matrix<double, 6, 6> final_P_extrinsics = Eigen::Matrix<double, 6, 6>::Zero();
  std::vector<BackendTimings> timings;
};

// init_rot_std_rad etc.: the initial covariance given to the filter; with perturb_initial the
// initial estimate is drawn from it (a consistent start, needed for a meaningful NEES).
struct SimInit {
  double rot_std_rad = 0.003;
  double vel_std_m_s = 0.02;
  double pos_std_m = 0.005;
};

SimRunResult runEstimatorOnSim(const SimData& d, const EstimatorOptions& eo, unsigned seed, bool perturb_initial,
                               const SimInit& init = SimInit(), const FeatureSimOptions* so = nullptr);

}  // namespace test
}  // namespace mono_msckf
