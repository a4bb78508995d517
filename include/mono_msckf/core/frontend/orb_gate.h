// ORB-descriptor gate for optical-flow tracks (paper section 5).
//
// Each tracked feature gets a 256-bit ORB-style descriptor in both frames: orientation from the
// intensity centroid of a radius-15 disc (as in ORB), then 256 binary intensity comparisons of a
// smoothed image at point pairs rotated by that orientation. The Hamming distance of the two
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
#include <vector>

#include <opencv2/core.hpp>

namespace mono_msckf {

using OrbDescriptor = std::array<std::uint64_t, 4>;

inline int hammingDistance(const OrbDescriptor& a, const OrbDescriptor& b) {
  return __builtin_popcountll(a[0] ^ b[0]) + __builtin_popcountll(a[1] ^ b[1]) +
         __builtin_popcountll(a[2] ^ b[2]) + __builtin_popcountll(a[3] ^ b[3]);
}

enum class GateDecision { kInlier, kAmbiguousInlier, kOutlier };
const char* toString(GateDecision d);

// kIntensityCentroid steers the pattern by the ORB orientation of each patch; kNone keeps it upright.
// Measured on real EuRoC frames (test_orb_gate): the centroid angle of Shi-Tomasi corners is noisy
// enough to raise matched distances (mean 11.4 vs 7.6) and, because every patch is turned to the same
// canonical direction, to correlate the bits of different corners (unmatched mean 99 vs 126); the
// gate then keeps 90% instead of 97% of true pairs. Between two frames 50 ms apart the image barely
// rotates (paper section 5, reason 2), so kNone is the default; kIntensityCentroid is the paper's
// exact recipe and stays available.
enum class OrbOrientation { kNone, kIntensityCentroid };

struct OrbGateOptions {
  bool enabled = true;
  OrbOrientation orientation = OrbOrientation::kNone;
  // Peaks and spreads of the Hamming-distance distributions (0..256) of matched and unmatched pairs.
  // Paper (OpenCV's learned ORB pattern): matched peak 18.5, unmatched peak 124.7, unmatched sigma 21.8.
  // Defaults: measured with this descriptor (kNone) on real EuRoC frames: matched pairs of known
  // rotation warps (peak 6, std 6.6) and reversed-order pairs (peak 125, std 33); see
  // scripts/orb_histograms.py to re-estimate them on other data.
  double matched_peak = 6.0;
  double matched_sigma = 6.6;
  double unmatched_peak = 125.0;
  double unmatched_sigma = 33.0;
  double blur_sigma_px = 2.0;     // Gaussian smoothing before the binary tests (7x7 kernel)

  std::string validate() const;
  void print(std::ostream& os) const;
};

GateDecision classifyOrbDistance(int distance, const OrbGateOptions& options);

// Descriptor computation on one image: prepare() once per image, then compute() per point.
class OrbExtractor {
 public:
  static constexpr int kPatchRadius = 15;  // orientation disc and test-point disc radius, px

  explicit OrbExtractor(double blur_sigma_px = 2.0, bool steer = false);

  // gray: 8-bit single channel. Pads (reflect) so that points up to the image edge get descriptors.
  void prepare(const cv::Mat& gray);
  // Descriptor at a sub-pixel point (rounded to the nearest pixel). False outside the image.
  bool compute(const cv::Point2f& px, OrbDescriptor* d) const;
  // Orientation (rad) of the intensity centroid at px (exposed for tests).
  double orientation(const cv::Point2f& px) const;

  // The 256 test pairs (x1, y1, x2, y2), px, before rotation.
  const std::vector<std::array<int8_t, 4>>& pattern() const { return pattern_; }

 private:
  double blur_sigma_;
  bool steer_;
  std::vector<std::array<int8_t, 4>> pattern_;
  std::vector<int> disc_half_width_;  // per row dy in [-R, R]: max |dx| inside the disc
  cv::Mat padded_;                    // raw image with a border, for the orientation
  cv::Mat smoothed_;                  // blurred padded image, for the tests
  int pad_ = 0;
  cv::Size size_;
};

}  // namespace mono_msckf
