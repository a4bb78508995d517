// Up-to-scale structure from motion over the initializer's keyframes (vision only):
//  1. reference pair: the earliest keyframe l sharing enough tracks with the last one whose
//     rotation-compensated parallax is large enough (the rotation that best explains the bearing
//     changes is removed first, so a camera that only turns does not pass);
//  2. relative pose l -> last by the essential matrix (5-point, RANSAC), |baseline| = 1;
//  3. triangulation, then PnP (RANSAC) for the other keyframes, triangulating new tracks as poses
//     become known;
//  4. bundle adjustment of poses and inverse depths (keyframe l fixed, baseline length held).
// Poses are those of the camera in the frame of camera l ("v", the visual reference frame).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/init/reprojection.h"

namespace mono_msckf {
namespace init {

struct SfmOptions {
  double focal_px = 460.0;            // nominal focal length: converts the pixel thresholds below
  double pixel_noise_px = 1.0;        // observation std, whitens the bundle adjustment
  double min_parallax_deg = 1.0;      // median rotation-compensated parallax of the reference pair
  int min_tracks = 20;                // tracks shared by the reference pair
  double ransac_threshold_px = 3.0;   // essential matrix and PnP inlier threshold (~3 sigma)
  int min_pnp_points = 10;            // triangulated points a keyframe must see
  double min_triangulation_deg = 1.5; // ray angle below which a track is not triangulated
  double huber_px = 2.0;              // robust loss of the bundle adjustment
  int ba_iterations = 15;
};

struct SfmLandmark {
  std::uint64_t id = 0;
  int anchor = -1;                               // keyframe index of the anchor observation
  Vec2 uv_anchor = Vec2::Zero();
  double rho = 0.0;                              // inverse depth in the anchor camera (SfM units)
  std::vector<std::pair<int, Vec2>> obs;         // other observations: keyframe index, uv_norm
};

struct SfmResult {
  int reference = -1;                 // keyframe l (camera l is the frame v)
  std::vector<CameraPose> cams;       // per keyframe: R_v_c, p_c_in_v
  std::vector<SfmLandmark> landmarks;
  double parallax_deg = 0.0;          // of the reference pair
  int pair_tracks = 0;                // tracks shared by the reference pair
  double reproj_rms_px = 0.0;         // after bundle adjustment
  double reproj_max_px = 0.0;
  int observations = 0;               // residuals in the bundle adjustment
  int ba_iterations = 0;
};

// Median angle between the bearings of b and those of a rotated by the best-fit rotation a -> b;
// R_b_a_out (optional) receives that rotation. Pure rotation gives the noise level.
double rotationCompensatedParallaxDeg(const std::vector<Vec3>& bearings_a, const std::vector<Vec3>& bearings_b,
                                      Mat3* R_b_a_out = nullptr);

// Multi-view linear triangulation in frame v; false when a depth is not positive.
bool triangulateLinear(const std::vector<CameraPose>& cams, const std::vector<std::pair<int, Vec2>>& obs,
                       Vec3* X_in_v);

bool solveSfm(const std::vector<FeatureFrame>& keyframes, const SfmOptions& opt, SfmResult* out, std::string* why);

}  // namespace init
}  // namespace mono_msckf
