// Pyramidal Lucas-Kanade tracking from the previous frame to the current one, optionally seeded with
// predicted positions (the gyro-predicted rotation, see predictWithRotation), with a forward-backward
// check: a point is kept only if tracking it back from the current frame lands within
// fb_threshold_px of where it started (catches drift onto a neighbouring corner and occlusions).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

struct KltOptions {
  // Square search window at every level. 21, not the cheaper 15: on the full-length renders (4
  // motions x 3 seeds) 15, 17 and 19 px gave a mean ATE of 0.0123-0.0125 m against 0.0112 m at
  // 21 px, and 15 px kept 53 of 112 tracks through a 27 % zoom against 61 (test_frontend_anchor),
  // for 11 % fewer instructions in the whole runner (callgrind, 300 frames).
  int window_px = 21;
  int pyramid_levels = 3;         // levels including the full-resolution one (OpenCV maxLevel = levels - 1)
  int max_iterations = 30;
  double epsilon_px = 0.01;       // stop when an iteration moves less than this
  double min_eig_threshold = 1e-4;  // OpenCV's minEigThreshold: rejects textureless windows
  bool forward_backward = true;
  double fb_threshold_px = 1.0;
  // Backward pass through only the pyramid levels a point needs. A point whose forward result moved
  // d px from its seed goes back through the fewest levels whose reach covers d, up to all of them;
  // the reach of a level is fb_basin_px times its scale: levels 0..L reach fb_basin_px * 2^L. With
  // 0, every point goes back through all levels. Why: the backward pass starts d px from where it
  // must end, and a small d needs no coarse level. 3 px saved 8 % of the offline runner's CPU time
  // at the same ATE over 12 renders (README, "Offline speed"). On rotation warps of a real frame it
  // keeps 4 % more correct tracks, with the same share of wrong ones (test_frontend_tracker).
  double fb_basin_px = 3.0;
  // Points whose seed the caller trusts (track()'s fine_first) go forward at full resolution first;
  // one that fails there, or lands further than forward_basin_px from its seed, is tracked again
  // through the whole pyramid from its seed. 0: every point through the whole pyramid. Why: each
  // level costs a full window set-up (bilinear patch and gradients), and seeded with the gyro
  // rotation plus the track's last unexplained flow (Frontend) about 94 % of the points land
  // within 3 px of the seed on the renders. Only for trusted seeds: from a seed far off, the full
  // resolution alone can settle in a wrong minimum near it that the backward check at full
  // resolution then confirms (test_frontend_tracker: twice the wrong tracks kept, unseeded). The
  // Frontend trusts seeds only with frontend/seed_with_last_flow (off by default).
  double forward_basin_px = 3.0;
  int border_px = 2;              // tracked points closer than this to the edge are dropped
  // cv::calcOpticalFlowPyrLK instead of our AVX2 kernel (lucas_kanade.h), which CPUs without AVX2
  // use anyway. The kernel is the same algorithm in float instead of fixed point: in the offline
  // runner it takes 0.3x OpenCV's CPU time, and 99.2 % of the points land within 0.05 px of
  // OpenCV's result on rotation warps of a real frame (test_lucas_kanade).
  bool opencv_lk = false;

  std::string validate() const;  // every bad value, one per line; empty when valid
  void print(std::ostream& os) const;
};
// Keys under frontend/klt/ (config/option_list.h).
const OptionList<KltOptions>& kltOptionList();

// What the last track() call did, for tests and diagnostics.
struct KltStats {
  int points = 0;                  // points given
  int forward_full_pyramid = 0;    // tracked forward through the whole pyramid (all but the fine-first successes)
  int backward_full_resolution = 0;  // checked backward at full resolution only (fb_basin_px)
};

class KltTracker {
 public:
  explicit KltTracker(const KltOptions& options) : options_(options) {}

  // Pyramid of an 8-bit gray image (cv::buildOpticalFlowPyramid, with derivative images only when
  // OpenCV's tracker is used), built once per frame and reused as the "previous" pyramid at the next
  // frame.
  void buildPyramid(const cv::Mat& gray, std::vector<cv::Mat>* pyramid) const;
  // The image of a buildPyramid output at `level` (0: full resolution), with or without derivative
  // entries between the images; null when the pyramid has no such level.
  static const cv::Mat* pyramidLevel(const std::vector<cv::Mat>& pyramid, int level);

  // Tracks prev_px from prev to cur. predicted_px (same size as prev_px, or null) seeds the search.
  // fine_first (same size, or null: none) marks the points whose seed is trusted to be within a
  // few pixels (forward_basin_px). ok[i] = 1 when point i was tracked, passed the forward-backward
  // check and lies inside the image.
  void track(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& cur_pyramid,
             const cv::Size& image_size, const std::vector<cv::Point2f>& prev_px,
             const std::vector<cv::Point2f>* predicted_px, std::vector<cv::Point2f>* cur_px,
             std::vector<unsigned char>* ok, const std::vector<unsigned char>* fine_first = nullptr) const;

  const KltOptions& options() const { return options_; }
  const KltStats& lastStats() const { return stats_; }

 private:
  // Forward pass from the seeds in *cur_px (see forward_basin_px); status_ holds the outcome.
  void trackForward(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& cur_pyramid,
                    const std::vector<cv::Point2f>& prev_px, const std::vector<unsigned char>* fine_first,
                    std::vector<cv::Point2f>* cur_px) const;

  // One Lucas-Kanade call (cv::calcOpticalFlowPyrLK's contract with an initial flow in *to).
  void lucasKanade(const std::vector<cv::Mat>& from_pyramid, const std::vector<cv::Mat>& to_pyramid,
                   const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>* to, std::vector<unsigned char>* status,
                   int max_level) const;

  KltOptions options_;
  mutable KltStats stats_;
  // Scratch buffers, reused to avoid per-frame allocations.
  mutable std::vector<cv::Point2f> back_, group_fwd_, group_back_;
  mutable std::vector<std::size_t> group_idx_;
  mutable std::vector<cv::Point2f> seed_, fine_prev_, fine_cur_, retry_prev_, retry_cur_;
  mutable std::vector<std::size_t> fine_idx_;
  mutable std::vector<std::size_t> retry_idx_;
  mutable std::vector<unsigned char> status_retry_;
  mutable std::vector<unsigned char> status_, status_back_;
  mutable std::vector<int> back_levels_;
  mutable std::vector<float> err_;
};

// Where a point seen at prev_px in the previous frame appears in the current frame if the camera only
// rotated: px_cur = project(R_cprev_ccur^T * ray(prev_px)). R_cprev_ccur rotates current-camera vectors
// into the previous camera frame. Points whose prediction fails (behind the camera, far outside the
// image) keep their previous position.
void predictWithRotation(const CameraModel& camera, const Mat3& R_cprev_ccur, const std::vector<cv::Point2f>& prev_px,
                         std::vector<cv::Point2f>* predicted_px);

}  // namespace mono_msckf
