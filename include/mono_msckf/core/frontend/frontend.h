// The visual front-end: one gray image in, one FeatureFrame out (paper section 5 and Figure 4).
// Per frame: input checks -> gyro rotation since the last frame -> seeded pyramidal KLT with
// forward-backward check -> affine refinement against each track's first patch -> RANSAC ->
// ORB-distance gate -> grid refill with Shi-Tomasi corners.
// ROS-free; the image-processor nodelet and the offline runner both wrap it. Not thread-safe: call
// addImu() and process() from one thread (or guard them together).
#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/types/extrinsics.h"
#include "mono_msckf/core/frontend/anchor_refiner.h"
#include "mono_msckf/core/frontend/detector.h"
#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/frontend/orb_gate.h"
#include "mono_msckf/core/frontend/outliers.h"
#include "mono_msckf/core/frontend/tracker.h"
#include "mono_msckf/core/imu/imu_buffer.h"

namespace mono_msckf {

struct FrontendOptions {
  DetectorOptions detector;
  KltOptions klt;
  AnchorOptions anchor;
  RansacOptions ransac;
  OrbGateOptions orb_gate;
  enum class Equalization { kNone, kHistogram, kClahe };
  Equalization equalization = Equalization::kNone;
  double clahe_clip_limit = 2.0;
  bool use_gyro_prediction = true;
  // The KLT seed adds to the gyro's rotation-only prediction the part of the track's last image
  // motion that the rotation did not explain (translation and parallax), which changes little over
  // one frame interval. From the rotation alone a third of the points on the renders land more than
  // 6 px from their seed, with this one 3 % (V1_02, V1_03 60 s), so the KLT passes at full
  // resolution (klt/forward_basin_px, fb_basin_px) serve nearly every point: the offline runner
  // 1.16-1.48x faster (16 alternating runs, 4 renders), CPU time -12 to -28 %. Off by default:
  // over 76 renders the ATE is 2 % higher on the geometric mean, over the 20 full-length flights 8 %
  // (better on 7), with the same track accuracy but more long tracks that slide (README, "Front-end").
  bool seed_with_last_flow = false;
  // Larger gyro rotation between two frames: the views barely overlap, tracks are reset.
  double max_rotation_rad = 0.35;        // 20 deg
  // Longer gap between two frames: tracks are reset (the scene may have changed completely).
  double max_frame_gap_s = 0.5;
  // The gyro may lag the image by this much: the last reading is held over the missing part.
  double max_gyro_extrapolation_s = 0.03;
  // Image quality: mean below / above these, or standard deviation below min_std: no features.
  double min_mean_intensity = 8.0;
  double max_mean_intensity = 247.0;
  double min_std_intensity = 3.0;

  std::string validate() const;  // every bad value, one per line; empty when valid
  void print(std::ostream& os) const;
};
// Every key under frontend/, the components' included (config/option_list.h).
const OptionList<FrontendOptions>& frontendOptionList();

// What happened to each track in the last frame, for the debug image.
struct DebugTrack {
  enum class Status : std::uint8_t { kNew, kInlier, kAmbiguousInlier, kLostKlt, kRansacOutlier, kGateOutlier };
  std::uint64_t id = 0;
  cv::Point2f prev_px, cur_px;  // prev_px == cur_px for new features
  Status status = Status::kNew;
  int orb_distance = -1;        // -1 when not computed
};

// The part of a frame's work that needs the image alone: the checks that need no history, gray
// conversion, the quality statistics, equalization, the KLT pyramid and the ORB integral image.
// Frontend::prepare() reads only options and calibration, so a pipeline may prepare frame k+1 on
// another thread while process() tracks frame k (the offline runner does: 17 % of the front-end
// thread's instructions leave it). process() hands the buffers of an older frame back in the
// PreparedImage, and prepare() reuses them when their sizes fit: one PreparedImage used frame after
// frame allocates nothing.
struct PreparedImage {
  bool accepted = false;          // false: refused, `warning` says why
  std::string warning;            // why refused, or what was done (colour converted); empty if nothing
  cv::Mat gray;                   // 8-bit mono, equalized when configured
  bool usable = false;            // mean and std inside the limits: worth tracking in
  double mean = 0.0, stddev = 0.0;  // of the image before equalization, gray levels
  std::vector<cv::Mat> pyramid;   // KLT pyramid (with derivatives) of `gray` when usable
  OrbImage orb;                   // ORB gate's padded integral image when usable and the gate is on
  double pyramid_ms = 0.0, orb_ms = 0.0, total_ms = 0.0;  // its cost, counted in the frame's timings
};

struct FrontendDebug {
  double t_s = 0.0;
  std::vector<DebugTrack> tracks;
  RansacResult ransac;
};

class Frontend {
 public:
  Frontend(const CameraModel& camera, const Extrinsics& camera_to_body, const FrontendOptions& options);

  // Keeps the gyro (the rotation between frames is integrated from it). Bad samples are dropped and
  // counted (imuRejected()).
  void addImu(const ImuSample& sample);
  // Gyro bias subtracted before integration (the back-end may feed its estimate back); default 0.
  void setGyroBias(const Vec3& bg_rad_s) { gyro_bias_ = bg_rad_s; }

  // Processes one image taken at t_s. Returns true when *out holds a frame (possibly with no
  // features, e.g. a black image: all tracks ended); false when the image was refused (empty, wrong
  // size or type, older than the last one) and nothing changed. *warning (if not null) is set to a
  // human-readable reason whenever something was not normal, else cleared.
  bool process(const cv::Mat& image, double t_s, FeatureFrame* out, std::string* warning);
  // The same in two halves: prepare() (const: any thread, no track state) and process() of what it
  // made. process(image) is prepare() then process(prepared): the results are identical.
  void prepare(const cv::Mat& image, PreparedImage* out) const;
  bool process(PreparedImage&& image, double t_s, FeatureFrame* out, std::string* warning);

  // Drops every track (new ids afterwards); keeps the IMU buffer.
  void reset();

  const FrontendDebug& debug() const { return debug_; }
  const KltStats& kltStats() const { return tracker_.lastStats(); }  // of the last tracked frame
  const FrontendOptions& options() const { return options_; }
  const CameraModel& camera() const { return camera_; }
  std::size_t imuRejected() const { return imu_rejected_; }
  std::uint64_t nextId() const { return next_id_; }

  // Rotation R_cprev_ccur between two times from the buffered gyro, camera-IMU extrinsic applied
  // (R_c_b R_bprev_bcur R_b_c). False when the gyro does not cover [t0, t1].
  bool gyroRotation(double t0_s, double t1_s, Mat3* R_cprev_ccur) const;

 private:
  struct Track {
    std::uint64_t id = 0;
    cv::Point2f px;
    Eigen::Vector2d uv_norm = Eigen::Vector2d::Zero();
    int length = 1;
    OrbDescriptor descriptor{};
    bool has_descriptor = false;
    GateResult gate = GateResult::kNew;
    double orb_angle_rad = 0.0;  // pattern angle of `descriptor` (OrbOrientation::kGyro)
    AnchorPatch anchor;
    bool reanchor = false;  // take a new anchor at the current frame
    // The last frame's image motion minus its rotation-only prediction (px); 0 for a new track.
    cv::Point2f unexplained_flow{0.0f, 0.0f};
  };

  bool checkTime(double t_s, std::string* warning) const;
  void trackFromPrevious(double t_s, std::string* warning, FeatureFrame* out);
  void addNewFeatures(FeatureFrame* out);
  void fillOutput(double t_s, FeatureFrame* out) const;

  CameraModel camera_;
  Extrinsics extrinsics_;
  Mat3 R_b_c_ = Mat3::Identity();
  FrontendOptions options_;
  GridDetector detector_;
  KltTracker tracker_;
  AnchorRefiner refiner_;
  OrbExtractor orb_;
  ImuBuffer imu_;
  Vec3 gyro_bias_ = Vec3::Zero();
  std::size_t imu_rejected_ = 0;

  bool has_prev_ = false;
  double prev_t_s_ = 0.0;
  std::vector<cv::Mat> prev_pyramid_, cur_pyramid_;
  cv::Mat gray_;
  std::vector<Track> tracks_;
  std::uint64_t next_id_ = 1;
  FrontendDebug debug_;
  PreparedImage spare_;  // process(image)'s PreparedImage, its buffers reused from frame to frame
};

// A BGR debug image: tracks coloured by their fate in the last frame (green: ORB inlier, yellow:
// ambiguous inlier, blue: new, red: ORB outlier, magenta: RANSAC outlier, grey: lost by KLT),
// with the flow line from the previous position.
cv::Mat drawFrontendDebug(const cv::Mat& image, const FrontendDebug& debug);

}  // namespace mono_msckf
