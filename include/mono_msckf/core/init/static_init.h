// Static initialization (paper 6.2, Algorithm 1): detect a still scene from the tracks, confirmed
// by the IMU, then initialize the IMU state from the IMU samples of that still interval:
//   b_g = mean gyro;  R_w_b = FromTwoVectors(mean accel, +z) (yaw free);  v = p = 0;  b_a = 0.
// The mean over the whole interval (estimator/still_min_frames: 0.85 s at 20 Hz; longer, up to
// still_max_window_s, when the IMU check made it wait) averages rotor vibration away (0.5 m/s^2 std
// -> ~0.04 m/s^2 on the mean, 0.2 deg of tilt); the vibration level is checked against a limit so a
// platform carried by hand (moving, not vibrating) is not taken as still.
// Still-scene test (issue 10): a high quantile (still_displacement_quantile) of the per-track
// displacements, frame to frame and since the track's first still frame, not the single largest:
// under gain jitter or an exposure step a few of ~150 tracks jump by a pixel while the scene stands.
// A track born inside the interval (tracks replaced after a gain step) is measured from its own
// first frame, so replacing tracks does not restart the interval; a frame where most tracks were
// replaced at once cannot be judged and holds the interval (at most two in a row). The IMU confirms over the whole
// interval (initialize()): its spread over a single 50 ms frame interval is no test, the real
// EuRoC rotors alone reach 0.15 rad/s of gyro std there (0.04 over the 4.7 s).
#pragma once

#include <string>
#include <unordered_map>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/imu/imu_buffer.h"

namespace mono_msckf {

struct StaticInitOptions {
  // Still-scene test (keys estimator/still_*).
  double max_displacement_px = 0.8;     // max feature motion between frames to call it still
  double displacement_quantile = 0.8;   // quantile of the track displacements judged (not the max:
                                        //   a few tracks jump under gain jitter)
  int min_frames = 18;                  // consecutive still frames before initializing (0.85 s at 20 Hz)
  int min_tracked_features = 20;        // fewer than this: cannot judge motion
  double max_imu_gap_s = 0.05;          // a longer IMU gap in the still interval: wait
  double max_window_s = 3.0;            // IMU averaged over the last <= this much of the still
                                        //   interval (a long wait, or IMU that started late, still
                                        //   initializes once the window is covered)
  double max_accel_std_m_s2 = 2.0;      // beyond: the platform is not still (rotor vibration ~0.5)
  double max_gyro_std_rad_s = 0.1;
  // Initial covariance of the state it starts (keys estimator/init_*), std devs.
  double roll_pitch_std_rad = 0.02;
  double yaw_std_rad = 1e-4;            // yaw is unobservable and arbitrary: near zero
  double pos_std_m = 1e-4;
  double vel_std_m_s = 0.05;
  double bg_std_rad_s = 0.005;
  double ba_std_m_s2 = 0.1;
};
// Keys (estimator/still_*, estimator/init_*) and checks (config/option_list.h).
const OptionList<StaticInitOptions>& staticInitOptionList();

enum class StillStatus {
  kStill,             // the frame extends the still interval
  kMoving,            // displacement above the threshold: interval restarted
  kTooFewFeatures,    // cannot judge motion: interval restarted
  kBadFrame,          // non-monotonic time or no displacement figure
};
const char* toString(StillStatus s);

struct StaticInitResult {
  ImuState state;
  Mat15 P = Mat15::Zero();
  double still_start_s = 0.0;
  int imu_samples = 0;
  Vec3 accel_std_m_s2 = Vec3::Zero();
  Vec3 gyro_std_rad_s = Vec3::Zero();
};

class StaticInitializer {
 public:
  // gravity_in_w: the propagator's (world z up), the direction the mean accelerometer is aligned to.
  StaticInitializer(const StaticInitOptions& opt, const Vec3& gravity_in_w) : opt_(opt), gravity_in_w_(gravity_in_w) {}

  // Feeds a frame to the still-scene detector.
  StillStatus addFrame(const FeatureFrame& f);
  // Displacement quantile of the last frame (frame to frame) [px]; negative when not judged.
  double lastDisplacementPx() const { return last_step_px_; }
  // Consecutive still frames so far (Algorithm 1's counter).
  int stillFrames() const { return counter_; }
  bool stillLongEnough() const { return counter_ >= opt_.min_frames; }
  double stillStart() const { return start_t_; }

  // Algorithm 1, step 2, over [max(stillStart(), t_end_s - still_max_window_s), t_end_s]. False
  // with the reason if the IMU does not cover that interval (or has a gap), or the IMU says the
  // platform moved; the caller keeps feeding frames (the window slides over covered IMU).
  bool initialize(const ImuBuffer& imu, double t_end_s, StaticInitResult* out, std::string* why) const;

  void reset();

 private:
  void restart(const FeatureFrame& f);
  // Quantiles of the per-track displacements to the previous frame and to each track's first
  // still frame; *common = tracks seen in the previous frame. Updates the stored positions.
  void displacements(const FeatureFrame& f, double* step_px, double* total_px, int* common);

  StaticInitOptions opt_;
  Vec3 gravity_in_w_;
  static constexpr int kMaxHeldFrames = 2;
  int counter_ = 0;
  int held_ = 0;  // consecutive frames with too few continued tracks to judge
  double start_t_ = 0.0;
  double last_t_ = -1e300;
  double last_step_px_ = -1.0;
  std::unordered_map<std::uint64_t, Eigen::Vector2f> start_px_;  // pix_prev of Algorithm 1 (per track)
  std::unordered_map<std::uint64_t, Eigen::Vector2f> prev_px_;   // previous frame's positions
};

}  // namespace mono_msckf
