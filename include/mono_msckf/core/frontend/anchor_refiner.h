// Drift-free sub-pixel refinement of KLT tracks against the patch each track was first seen with
// (its anchor). Every frame, the affine warp that maps the anchor patch onto the current image is
// re-estimated by inverse-compositional Gauss-Newton, with the patch gain and offset normalized out;
// the warp's translation is the track's position.
//
// Why: frame-to-frame translational KLT is biased when a patch scales (the camera moves toward or
// away from the surface): the best translation of a scaled patch is pulled toward the patch's
// gradient-energy centroid, by (1 - 1/scale) times its offset from the tracked point, and these
// pulls add up frame after frame. On a scripts/simulate render (V1_02 motion, image noise 1.5) the
// median error of a KLT track against the true projection of its surface point grows from 0.03 px
// after one frame to 0.24 px after 20 (p90 0.70 px); refined against the anchor it stays at 0.05 px
// (p90 0.14 px). Pure translational KLT against the anchor does not help (0.82 px after 20 frames on
// a noise-free render): the affine part is what removes the scale bias.
//
// Conventions: x is a pixel offset from the anchor point in the anchor image (a window_px x
// window_px grid centred on 0); the warp maps it to the current image at A x + b (pixels).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "mono_msckf/core/config/option_list.h"

namespace mono_msckf {

struct AnchorOptions {
  bool enabled = true;
  int window_px = 21;               // square template side (odd)
  int max_iterations = 10;          // Gauss-Newton iterations per frame at most
  double epsilon_px = 0.005;        // stop when an iteration moves the point less than this
  // The refined point is refused (the KLT result is kept and the track re-anchored there) when it
  // lands further than this from the KLT result, or when the aligned patches correlate less than
  // min_ncc (occlusion, a specular change).
  double max_correction_px = 1.5;
  double min_ncc = 0.85;
  // The warp's linear part stretching or shrinking the patch by more than this factor (either
  // direction) re-anchors the track at the current frame: a patch seen that differently no longer
  // aligns reliably in one step.
  double max_stretch = 1.4;

  std::string validate() const;  // every bad value, one per line; empty when valid
  void print(std::ostream& os) const;
};
// Keys under frontend/klt/anchor_ (config/option_list.h).
const OptionList<AnchorOptions>& anchorOptionList();

// The anchor of one track: its zero-mean template, the steepest-descent images of the template
// (the six warp-parameter derivatives of every window pixel) and the warp onto the image it was
// last refined in. Arrays hold window_px^2 values, row-major, zero-padded to a multiple of 8.
struct AnchorPatch {
  std::vector<float> values;   // zero-mean template (gray levels)
  std::vector<float> sd;       // 6 arrays back to back: gx x, gx y, gy x, gy y, gx, gy
  Eigen::Matrix<double, 6, 1> sd_sum = Eigen::Matrix<double, 6, 1>::Zero();     // sum of each array
  Eigen::Matrix<double, 6, 1> sd_dot_values = Eigen::Matrix<double, 6, 1>::Zero();  // its dot with values
  Eigen::Matrix<double, 6, 6> H_inv = Eigen::Matrix<double, 6, 6>::Zero();  // inverse Gauss-Newton Hessian
  double norm = 0.0;           // sqrt(sum values^2)
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  bool valid = false;
};

class AnchorRefiner {
 public:
  explicit AnchorRefiner(const AnchorOptions& options);

  // Takes the anchor of a track seen at px in gray (8-bit). False (patch->valid = false) when the
  // window, with a 1 px margin for the gradients, leaves the image or is textureless.
  bool anchor(const cv::Mat& gray, const cv::Point2f& px, AnchorPatch* patch) const;

  enum class Result { kRefined, kRefused, kRefinedReanchor };
  // Refines klt_px, a track's KLT position in gray, starting from the warp the patch holds with its
  // translation moved to klt_px. kRefined / kRefinedReanchor: *refined_px is the refined point and
  // the patch holds the new warp (re-anchor it at the current frame on kRefinedReanchor: the
  // patch is too distorted); kRefused: *refined_px = klt_px and the patch must be re-anchored.
  Result refine(const cv::Mat& gray, const cv::Point2f& klt_px, AnchorPatch* patch, cv::Point2f* refined_px,
                double* ncc = nullptr) const;

  const AnchorOptions& options() const { return options_; }

  // Whether refine() on gray runs the AVX2 + FMA kernels: the CPU has them and gray is a view with
  // a border (its gather reads 2 bytes past a window's last pixel), as the KLT pyramid's
  // full-resolution level is. Otherwise SSE2; both give the same refinement to float rounding.
  static bool usesAvx2(const cv::Mat& gray);

 private:
  int window_px_;
  std::size_t n_ = 0;       // window pixels
  std::size_t padded_ = 0;  // n_ rounded up to a multiple of 8
  AnchorOptions options_;
  std::vector<float> offs_x_, offs_y_;  // the window's offsets, row-major
  mutable std::vector<float> warped_, side_;
};

}  // namespace mono_msckf
