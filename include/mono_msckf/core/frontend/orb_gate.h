// ORB-descriptor gate for optical-flow tracks (paper section 5).
//
// Each tracked feature gets a 256-bit ORB-style descriptor in both frames: 256 binary comparisons of
// 5x5 box sums (ORB's sub-window tests, read from an integral image: cheaper than smoothing the
// whole image) at point pairs inside a radius-15 disc, optionally rotated by the intensity-centroid
// orientation of ORB (see OrbOrientation). The Hamming distance of the two
// descriptors of one track is classified as the paper describes:
//   d <= matched_peak                  -> inlier
//   d >= unmatched_peak                -> outlier
//   in between                         -> the closer distribution in Mahalanobis terms wins:
//        (d - matched_peak) / matched_sigma  <  (unmatched_peak - d) / unmatched_sigma  -> ambiguous inlier
// The comparison pattern is our own: 256 pairs drawn once from an isotropic Gaussian (sigma = 31/5 px,
// BRIEF's "G II" sampling) with a fixed seed and our own generator, clipped to the disc; it is not
// ORB's learned pattern, so the peaks differ slightly from the paper's (measured in test_orb_gate).
#pragma once

#include <array>
#include <cstdint>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/core/config/option_list.h"

namespace mono_msckf {

using OrbDescriptor = std::array<std::uint64_t, 4>;

inline int hammingDistance(const OrbDescriptor& a, const OrbDescriptor& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}

enum class GateDecision { kInlier, kAmbiguousInlier, kOutlier };
const char* toString(GateDecision d);

// How the comparison pattern is turned:
//  kNone: upright in every frame.
//  kIntensityCentroid: by the ORB orientation of each patch (the paper's recipe).
//  kGyro: by the in-image roll integrated from the gyro since the track started (the z component of
//         the inter-frame camera rotation), so the two descriptors of a pair see the patch in the same
//         orientation without estimating it from the image.
// Measured on real EuRoC frames (test_orb_gate): the centroid angle of Shi-Tomasi corners is noisy
// enough to raise matched distances (mean 12.0 vs 7.8) and, because every patch is turned to the same
// canonical direction, to correlate the bits of different corners (unmatched mean 101 vs 127); the
// gate then keeps 90% instead of 98% of true pairs. kNone loses true pairs once the camera rolls
// more than ~10 deg between frames; kGyro keeps them (see the roll test), hence the default.
enum class OrbOrientation { kNone, kIntensityCentroid, kGyro };
const char* toString(OrbOrientation o);

struct OrbGateOptions {
  bool enabled = true;
  OrbOrientation orientation = OrbOrientation::kGyro;
  // Peaks and spreads of the Hamming-distance distributions (0..256) of matched and unmatched pairs.
  // Paper (OpenCV's learned ORB pattern): matched peak 18.5, unmatched peak 124.7, unmatched sigma 21.8.
  // Defaults: measured with this descriptor (upright, 5x5 boxes) on real EuRoC frames
  // (test_orb_gate): matched pairs of known rotation warps, i.e. a moving camera (peak 8, std 6.8;
  // the static real frames give a sharper peak at 2-3), and reversed-order pairs (peak 127, std 32).
  // scripts/orb_histograms.py re-estimates them on other data.
  double matched_peak = 8.0;
  double matched_sigma = 6.8;
  double unmatched_peak = 127.0;
  double unmatched_sigma = 32.0;
  int box_px = 5;                 // side of the box whose sums the binary tests compare (odd)

  std::string validate() const;  // every bad value, one per line; empty when valid
  void print(std::ostream& os) const;
};
// Keys under frontend/orb_gate/ (config/option_list.h).
const OptionList<OrbGateOptions>& orbGateOptionList();

GateDecision classifyOrbDistance(int distance, const OrbGateOptions& options);

// One image made ready for descriptors: padded (reflect) so that points up to the image edge get
// them, and its integral image for the box sums. Built by OrbExtractor::prepareImage() (const, any
// thread), handed over with use().
struct OrbImage {
  cv::Mat padded;    // raw image with a border, for the orientation
  cv::Mat integral;  // integral image of `padded` (CV_32S)
  int pad = 0;       // border width, px
  cv::Size size;     // the image's own size
};

// Descriptor computation on one image: prepare() once per image, then compute() per point.
class OrbExtractor {
 public:
  static constexpr int kPatchRadius = 15;  // orientation disc and test-point disc radius, px

  explicit OrbExtractor(int box_px = 5, bool steer = false);

  // gray: 8-bit single channel. Pads (reflect) so that points up to the image edge get descriptors,
  // and builds the integral image.
  void prepare(const cv::Mat& gray) {
    prepareImage(gray, &spare_);
    use(&spare_);
  }
  // The two halves of prepare(): the first reads only this extractor's settings (and reuses *out's
  // buffers when their sizes fit); use() takes the image and hands back the previous one's buffers.
  void prepareImage(const cv::Mat& gray, OrbImage* out) const;
  void use(OrbImage* image) { std::swap(image_, *image); }
  // Descriptor at a sub-pixel point (rounded to the nearest pixel), pattern turned by the patch's
  // intensity-centroid orientation when `steer` was set, else upright. False outside the image.
  bool compute(const cv::Point2f& px, OrbDescriptor* d) const;
  // Same with the pattern turned by a given angle (rad, from image x towards image y).
  bool computeAt(const cv::Point2f& px, double angle_rad, OrbDescriptor* d) const;
  // Orientation (rad) of the intensity centroid at px (exposed for tests).
  double orientation(const cv::Point2f& px) const;

  // The 256 test pairs (x1, y1, x2, y2), px, before rotation.
  const std::vector<std::array<int8_t, 4>>& pattern() const { return pattern_; }

 private:
  int box_half_;
  bool steer_;
  std::vector<std::array<int8_t, 4>> pattern_;
  // The pattern by coordinate (x1 of every pair, then y1, x2, y2), for turning four pairs at once.
  std::array<std::array<float, 256>, 4> pattern_xy_;
  std::vector<int> disc_half_width_;  // per row dy in [-R, R]: max |dx| inside the disc
  // The box sums come from the integral image. A box filter of the whole padded image would let
  // each test read 2 sums instead of 8, but costs more than it saves: a frame's ~150 descriptors
  // read ~77,000 boxes, the image has ~410,000 pixels (callgrind: boxFilter 11x the instructions
  // of the integral).
  OrbImage image_;
  OrbImage spare_;  // prepare()'s buffers, reused from image to image
};

}  // namespace mono_msckf

