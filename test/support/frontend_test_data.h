// Test data for the visual front-end: the real EuRoC frames and IMU of V1_01_easy (first 4.7 s,
// ../shared/data), and rotation warps of a real frame whose true correspondence is known.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/core/camera/calibration.h"
#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {
namespace test {

std::string eurocMavDir();  // .../euroc/V1_01_easy_first5s/mav0

struct EurocFrames {
  std::vector<double> t_s;
  std::vector<cv::Mat> images;  // 8-bit gray, 752x480
};
// The first max_frames frames (all when <= 0). Empty on a read error (the test then fails).
EurocFrames loadEurocFrames(int max_frames = 0);
// IMU samples with t in [t0_s, t1_s].
std::vector<ImuSample> loadEurocImu(double t0_s, double t1_s);
CameraCalibration eurocCalibration();

// Image of the same scene seen by the camera rotated by R_c0_c1 (rotates camera-1 vectors into
// camera 0): out(u1) = src(distort(R_c0_c1 * undistort(u1))), bilinear, plus Gaussian noise of
// noise_sigma gray levels. *valid (optional) is 255 where the source pixel exists.
cv::Mat warpByRotation(const cv::Mat& src, const CameraModel& camera, const Mat3& R_c0_c1, double noise_sigma,
                       unsigned seed, cv::Mat* valid = nullptr);
// Where a pixel of the source lands in the warped image (false when it leaves the view).
bool trueWarpedPosition(const CameraModel& camera, const Mat3& R_c0_c1, const cv::Point2f& px0, cv::Point2f* px1);

double percentile(std::vector<double> v, double p);  // p in [0, 1]; NaN when empty

}  // namespace test
}  // namespace mono_msckf
