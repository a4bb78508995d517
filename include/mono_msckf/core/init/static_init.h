// Static initialization (paper 6.2, Algorithm 1): detect a still scene from the tracks alone,
// then initialize the IMU state from the IMU samples of that still interval:
//   b_g = mean gyro;  R_w_b = FromTwoVectors(mean accel, +z) (yaw free);  v = p = 0;  b_a = 0.
// The mean over the whole interval (>= 1 s at 200 Hz) averages rotor vibration away (0.5 m/s^2
// std -> ~0.035 m/s^2 on the mean, 0.2 deg of tilt); the vibration level is checked against a
// limit so a platform carried by hand (moving, not vibrating) is not taken as still.
#pragma once

#include <string>
#include <unordered_map>

#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/frontend/feature_frame.h"
#include "mono_msckf/core/imu/imu_buffer.h"

namespace mono_msckf {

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
  explicit StaticInitializer(const EstimatorOptions& opt) : opt_(opt) {}

  // Feeds a frame to the still-scene detector.
  StillStatus addFrame(const FeatureFrame& f);
  // Consecutive still frames so far (Algorithm 1's counter).
  int stillFrames() const { return counter_; }
  bool stillLongEnough() const { return counter_ >= opt_.still_min_frames; }
  double stillStart() const { return start_t_; }

  // Algorithm 1, step 2, over [max(stillStart(), t_end_s - still_max_window_s), t_end_s]. False
  // with the reason if the IMU does not cover that interval (or has a gap), or the IMU says the
  // platform moved; the caller keeps feeding frames (the window slides over covered IMU).
  bool initialize(const ImuBuffer& imu, double t_end_s, StaticInitResult* out, std::string* why) const;

  void reset();

 private:
  void restart(const FeatureFrame& f);

  EstimatorOptions opt_;
  int counter_ = 0;
  double start_t_ = 0.0;
  double last_t_ = -1e300;
  std::unordered_map<std::uint64_t, Eigen::Vector2f> start_px_;  // pix_prev of Algorithm 1
};

}  // namespace mono_msckf
