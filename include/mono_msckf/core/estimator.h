// The facade the ROS adapters and the offline runner call: IMU and feature frames in, state out.
// CONTRACT (filled in by the filter work, issue 4): the signatures below are what the nodelets and
// the offline runner code against; extend, do not break.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/imu/imu_types.h"
#include "mono_msckf/core/math/quaternion.h"
#include "mono_msckf/core/types/extrinsics.h"
#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/types/health.h"

namespace mono_msckf {

struct EstimatorOptions;  // defined in core/estimator_options.h (validate(), print())
struct FilterState;       // defined in core/filter/state.h

struct BackendTimings {  // milliseconds, one frame
  double propagate_ms = 0.0, augment_ms = 0.0, triangulate_ms = 0.0, update_ms = 0.0, prune_ms = 0.0,
         total_ms = 0.0;
  double dynamic_init_ms = 0.0;  // a dynamic-initialization attempt on this frame (0: none ran)
};

enum class InitMethod { kNone, kStillScene, kMotion };
const char* toString(InitMethod m);

struct EstimatorOutput {
  bool initialized = false;
  bool just_initialized = false;
  // On the frame that initialized (just_initialized): how, and for a start from motion the
  // initializer's keyframe states (oldest first, the last one is `state`; their metric scale and
  // gravity are what the initializer recovered). Empty otherwise.
  InitMethod init_method = InitMethod::kNone;
  std::vector<ImuState> init_window;
  Health health = Health::kNotInitialized;
  std::string health_message;
  ImuState state;                                   // at the frame time
  Extrinsics extrinsics;
  Eigen::Matrix<double, 6, 6> P_extrinsics = Eigen::Matrix<double, 6, 6>::Zero();  // [dtheta_bc, dp_c_in_b]; 0 if fixed
  // Camera calibration theta = [fx fy cx cy d0..d3] the filter models the camera with (the
  // configured one when fixed) and the std of each entry (0 when fixed or unused).
  Eigen::Matrix<double, 8, 1> camera_parameters = Eigen::Matrix<double, 8, 1>::Zero();
  Eigen::Matrix<double, 8, 1> camera_parameters_std = Eigen::Matrix<double, 8, 1>::Zero();
  int intrinsics_resets = 0;                        // implausible intrinsics reset to the config
  double time_offset_s = 0.0;                       // t_d estimate (filter/state.h), on top of the
  double time_offset_std_s = 0.0;                   //   configured timeshift; std 0 when not estimated
  int time_offset_resets = 0;                       // implausible t_d reset to 0 (since construction)
  double pixel_noise_px = 0.0;                      // image noise std in use (filter/pixel_noise.h)
  ImuNoise imu_noise;                               // IMU densities in use (imu/imu_noise_meter.h)
  Eigen::Matrix<double, 15, 15> P_imu;              // IMU error-state covariance [dth dv dp dbg dba]
  int features_used = 0;                            // in this frame's update
  std::vector<Vec3> points_in_w;                    // points triangulated this frame
  BackendTimings timings;
  // Extensions (issue 4): which frame this output belongs to, and whether it was processed now
  // (false: queued waiting for its IMU, or dropped; see Estimator::addFeatures).
  double frame_t_s = 0.0;
  bool frame_processed = false;
  int clones = 0;                                   // window size after this frame
  int candidates = 0;                               // tracks tried this frame (lost or at max length)
  int rejected_triangulation = 0;                   // of those: triangulation failed (any reason)
  int rejected_parallax = 0;                        //   of which: parallax too small
  int rejected_gate = 0;                            // triangulated but failed the chi-square gate
  int slam_features = 0;                            // landmarks in the state after this frame
  int slam_created = 0;                             // of those: created this frame
  int slam_updates = 0;                             // landmark observations used in this frame's update
  int slam_dropped = 0;                             // landmarks marginalized (track lost or gate failed)
  bool zupt_applied = false;                        // a still scene pinned the velocity to zero
  int gate_tested = 0;                              // features and landmark observations whose gate distance was computed
  double gate_nis = 0.0;                            //   sum of those distances r' S^-1 r
  int gate_dof = 0;                                 //   sum of their rows
  HealthStatistics health_stats;                    // the divergence monitor's window statistics
};

// The back-end: static initialization, then MSCKF propagation / augmentation / update / pruning.
//
// Feeding order: IMU and frames may interleave in any order as long as each stream is
// time-ordered. A frame whose IMU is not buffered yet (IMU arriving slightly after the image, as
// with nodelets) is QUEUED (at most max_pending_frames, each for at most max_frame_imu_wait_s of
// newer frames) and processed as soon as addImu() covers its timestamp; the output of such a frame
// is then retrieved with popOutput(). The offline runner feeds all IMU up to the frame time first,
// so every frame is processed inside addFeatures() and `out` holds its result.
class Estimator {
 public:
  explicit Estimator(const EstimatorOptions& options);  // throws std::invalid_argument if !validate().empty()
  ~Estimator();
  Estimator(const Estimator&) = delete;
  Estimator& operator=(const Estimator&) = delete;

  bool addImu(const ImuSample& s, std::string* warning);           // false = dropped, warning says why
  // false = frame dropped (warning says why). true = processed (out->frame_processed) or queued.
  bool addFeatures(const FeatureFrame& frame, EstimatorOutput* out, std::string* warning);
  void reset();
  // Before initialization only: forgets the frames seen so far (queued ones and the frame clock),
  // keeping the IMU. For a frame timeline that restarted after the IMU's (a bag looped: frames of
  // the old loop, delayed by the front-end, arrived after the IMU restart reset the filter and
  // would make every frame of the new loop look out of order). False (nothing done) once
  // initialized: then only reset() can start over.
  bool restartFrameTimeline();
  bool initialized() const;
  // Propagated to the newest IMU sample (for IMU-rate odometry), false before init.
  bool latestImuState(ImuState* s) const;
  const EstimatorOptions& options() const;

  // Extensions.
  // Initializes from a known IMU state and covariance (ground truth, tests, an external
  // initializer) instead of the static initializer. The IMU buffer must reach state.t_s by the
  // next frame. False (with the reason) if the input is not finite or P is not positive definite.
  bool initialize(const ImuState& state, const Eigen::Matrix<double, 15, 15>& P_imu, std::string* warning);
  // Outputs of queued frames processed later inside addImu(), oldest first.
  bool popOutput(EstimatorOutput* out);
  // Read-only view of the full filter state (clones, full covariance), for tests and tools.
  const FilterState& filterState() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
}  // namespace mono_msckf
