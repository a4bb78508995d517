// IMU propagation between two consecutive samples: nominal state, error-state transition
// Phi(k+1,k) and discrete process noise Q(k) (paper sections 3-4).
//
// Rotation model (paper 4.2.1): the axis-angle from b_k to b_{k+1} is the two-sample fit of
// eq. 65, phi = (w_k + w_{k+1}) dt / 2 + (w_k x w_{k+1}) dt^2 / 12, and the rotation at
// tau = t_k + s dt is Exp(s phi) (eq. 55). Velocity and position integrate the linearly
// interpolated specific force through that same rotation, with Exp(s phi) expanded to third
// order in its Rodrigues series (exact to ~|phi|^4, below 1e-8 at 200 Hz and 2 rad/s), so the
// nominal propagation and every Phi block below are integrals of one and the same polynomial model.
//
// Transition models:
//  * kClosedForm: every integral of eq. 38-47 solved in closed form on the model above. It is the
//    paper's "fully linear closed-form" formulation (eq. 69) without its truncations (eq. 69 keeps
//    only the [phi x] term of Exp(s phi) and approximates the specific force through p and v).
//  * kPaperEq69: eq. 37-49 with the integrals exactly as printed in eq. 69.
//  * kFirstOrder: I + F dt with F of eq. 30, the usual first-order discretization (for comparison).
// Process noise (eq. 72): Q = Phi G q G^T Phi^T dt, q = diag(n_g^2, n_a^2, n_wg^2, n_wa^2).
#pragma once

#include <string>

#include <Eigen/Core>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

enum class TransitionModel { kClosedForm, kPaperEq69, kFirstOrder };

struct PropagatorOptions {
  Vec3 gravity_in_w = Vec3(0.0, 0.0, -9.81);   // m/s^2, world z up
  ImuNoise noise;
  TransitionModel model = TransitionModel::kClosedForm;
  // A step longer than this is bridged with a warning (dropped samples).
  double warn_dt_s = 0.02;
  // A step longer than this is an IMU gap: refused, the state is left untouched.
  double max_dt_s = 0.5;
  // Across a bridged step the motion between its two samples was not measured: the true rate and
  // specific force may stray from the straight line between them by about this much (1 sigma), so
  // the step's process noise grows by it (white noise of density^2 = sigma^2 dt over the step, i.e.
  // an unknown offset of sigma held for dt). Without it a 0.3 s gap left the filter overconfident
  // and the ATE 6x worse.
  double gap_gyro_std_rad_s = 0.1;
  double gap_accel_std_m_s2 = 1.0;

  std::string validate() const;  // every bad value (the noise's too), one per line; empty when valid
};
// The propagation keys under estimator/ (the noise densities come from imu/).
const OptionList<PropagatorOptions>& propagatorOptionList();

enum class StepStatus {
  kOk,
  kBridgedLongStep,   // propagated, but dt > warn_dt_s
  kNonFiniteSample,   // refused
  kNonPositiveDt,     // refused: duplicate or backwards timestamp
  kGapTooLong,        // refused: dt > max_dt_s
  kNonFiniteState,    // refused: the state given was already corrupt
};
const char* toString(StepStatus status);
inline bool propagated(StepStatus s) { return s == StepStatus::kOk || s == StepStatus::kBridgedLongStep; }

class ImuPropagator {
 public:
  explicit ImuPropagator(const PropagatorOptions& options);

  // Propagates `state` from s0.t_s to s1.t_s using both samples (two-sample rotation fit).
  // state->t_s is set to s1.t_s. Phi and Q (15x15) may be null. On a refused step nothing is
  // written.
  StepStatus propagate(const ImuSample& s0, const ImuSample& s1, ImuState* state, Mat15* Phi,
                       Mat15* Q) const;

  // The discrete process noise of eq. 72 for a given Phi and dt.
  Mat15 processNoise(const Mat15& Phi, double dt) const;
  // The same for a bridged step (dt > warn_dt_s): eq. 72 plus the unmeasured motion of the gap.
  Mat15 bridgedProcessNoise(const Mat15& Phi, double dt) const;

  const PropagatorOptions& options() const { return options_; }
  // Propagates with these densities from now on (imu/imu_noise_meter.h raises them on vibration).
  void setNoise(const ImuNoise& noise);

 private:
  PropagatorOptions options_;
  Vec15 noise_diag_;  // diag(G q G^T): R R^T = I makes it constant
};

// Two-sample axis-angle of eq. 65 from two bias-corrected gyro readings.
Vec3 twoSampleAxisAngle(const Vec3& w0, const Vec3& w1, double dt);

// Error-state covariance propagation for the IMU block and its cross-covariance with every
// later block (extrinsics, clones): P_II <- Phi P_II Phi^T + Q, P_IX <- Phi P_IX, P_XI = P_IX^T.
// The IMU block must be the first 15 rows/cols of P. Phi must have the structure of eq. 74 (or be
// a product of such transitions): it is exploited for speed, checked in debug builds.
void propagateCovariance(const Mat15& Phi, const Mat15& Q, Eigen::MatrixXd* P);

// True when Phi has the block structure of eq. 74 (identity / zero blocks where the paper has them).
bool hasImuTransitionStructure(const Mat15& Phi, double tol);

}  // namespace mono_msckf
