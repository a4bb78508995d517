// Feature-level simulator for the filter tests and benchmarks: random landmarks in a room-sized
// box, a smooth trajectory, a noisy IMU with bias random walk (ADIS16448 densities by default),
// pinhole projection with pixel noise, feature tracks of limited length, FeatureFrame output and
// ground truth at every IMU sample and frame.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/imu/imu_types.h"
#include "support/trajectory.h"

namespace mono_msckf {
namespace test {

struct FeatureSimOptions {
  double t0_s = 1.0;
  double duration_s = 60.0;
  double imu_rate_hz = 200.0;
  double cam_rate_hz = 20.0;
  double cam_time_offset_s = 0.0013;   // frames fall between IMU samples (exercises interpolation)
  double image_stamp_delay_s = 0.0;    // frames are stamped this much after their exposure (a camera
                                       //   not hardware-synchronized: true t_d = -delay); truth stays
                                       //   at the exposure time
  int features_per_frame = 150;
  int num_landmarks = 2000;
  Vec3 room_min = Vec3(-6.0, -6.0, -0.5);   // m
  Vec3 room_max = Vec3(6.0, 6.0, 4.5);
  double min_horizontal_dist_m = 2.5;       // landmarks kept away from the flight area
  double focal_px = 460.0;
  int width_px = 752, height_px = 480;
  double pixel_noise_px = 1.0;
  double track_loss_prob = 0.03;            // per frame
  double outlier_prob = 0.0;                // per tracked observation: displaced by outlier_px
  double outlier_px = 20.0;                 //   in a random direction (a mismatch)
  double track_drift_px = 0.0;              // a track error that varies along the track: a random walk
                                            //   of this std per frame [px], zero where the track starts
  int max_track_frames = 40;                // a track ends after at most this many frames
  ImuNoise noise;                           // densities used to generate the IMU noise
  bool imu_noise = true;
  double bg_init_std_rad_s = 0.003;         // true initial biases drawn from N(0, std^2)
  double ba_init_std_m_s2 = 0.05;
  Vec3 gravity_in_w = Vec3(0.0, 0.0, -9.81);
  Extrinsics extrinsics = defaultExtrinsics();
  // A lens (resolution > 0): pixels px = camera_true.distort(uv) + pixel noise, and uv_norm their
  // undistortion under camera_nominal (what the filter is told), as the front-end does. Unset: an
  // ideal pinhole of focal_px centred on the image, with the noise added in normalized coordinates.
  CameraModel camera_true;
  CameraModel camera_nominal;
  SinusoidTrajectoryParams trajectory;
  std::uint32_t seed = 1;

  // Camera looking along body +x (EuRoC-like, slightly rotated), 5 cm lever arm.
  static Extrinsics defaultExtrinsics();
};

struct SimData {
  std::vector<ImuSample> imu;
  std::vector<ImuState> imu_truth;      // at each IMU sample (bias included)
  std::vector<FeatureFrame> frames;
  std::vector<ImuState> frame_truth;    // at each frame time
  std::vector<Vec3> landmarks;
  std::unordered_map<std::uint64_t, int> track_landmark;   // feature id -> landmark index
  Extrinsics extrinsics;
  SinusoidTrajectoryParams trajectory;
};

SimData simulate(const FeatureSimOptions& opt);

// Truth state at the first frame, to initialize a filter with.
ImuState truthAt(const SimData& d, double t);

}  // namespace test
}  // namespace mono_msckf
