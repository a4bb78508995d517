// Outlier rejection on tracked pairs with RANSAC, in undistorted normalized coordinates.
//
// Two-point RANSAC (default): the gyro gives the inter-frame rotation R = R_cprev_ccur, leaving only
// the translation direction t (2 dof). Coplanarity of x_prev, R x_cur and t gives one linear
// equation per pair, t . (R x_cur  x  x_prev) = 0, so two pairs fix t. The residual is the distance
// (px) of x_prev to its epipolar line. With (near) zero translation every t fits, so when the median
// rotation-compensated displacement is below static_displacement_px the model is "pure rotation
// plus a small common image shift" (the shift absorbs gyro-bias error) and a pair is an inlier when
// its compensated displacement is within threshold_px of the median one.
// Essential-matrix RANSAC (cv::findEssentialMat, 5 points, no gyro) is kept for comparison; the
// measurement that chose the default is in test/core/test_frontend_outliers.cpp and the README.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

enum class RansacMethod { kNone, kTwoPoint, kEssential };
const char* toString(RansacMethod m);

struct RansacOptions {
  RansacMethod method = RansacMethod::kTwoPoint;
  double threshold_px = 1.0;            // inlier: epipolar distance below this (px, at the focal length)
  double confidence = 0.99;             // adaptive number of iterations
  int max_iterations = 200;
  double static_displacement_px = 1.0;  // below this median compensated motion: pure-rotation model
  int min_pairs = 8;                    // fewer pairs: everything is kept (not enough to judge)
  std::uint32_t seed = 12345;           // deterministic results, frame after frame

  std::string validate() const;  // every bad value, one per line; empty when valid
  void print(std::ostream& os) const;
};
// Keys under frontend/ransac/ (config/option_list.h).
const OptionList<RansacOptions>& ransacOptionList();

struct RansacResult {
  int inliers = 0;
  int iterations = 0;
  bool static_model = false;  // the pure-rotation branch was used
  Vec3 t_dir = Vec3::Zero();  // unit translation direction (prev camera frame, up to sign), if estimated
};

// x_prev, x_cur: normalized coordinates of the same tracks in the previous and the current frame.
// focal_px converts normalized distances to pixels. inlier[i] is set to 1/0.
RansacResult rejectOutliers(const std::vector<Eigen::Vector2d>& x_prev, const std::vector<Eigen::Vector2d>& x_cur,
                            const Mat3& R_cprev_ccur, double focal_px, const RansacOptions& options,
                            std::vector<unsigned char>* inlier);

}  // namespace mono_msckf
