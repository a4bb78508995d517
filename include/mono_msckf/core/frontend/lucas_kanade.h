// Pyramidal translational Lucas-Kanade (Bouguet's coarse-to-fine scheme) with AVX2 + FMA, on the
// pyramids cv::buildOpticalFlowPyramid builds (derivatives not needed): the contract of
// cv::calcOpticalFlowPyrLK(prev, next, prev_px, next_px, status, err, win, max_level, criteria,
// OPTFLOW_USE_INITIAL_FLOW, min_eig) without err, in float arithmetic where OpenCV's is fixed-point.
//
// Why our own: OpenCV's tracker was about 38 % of the offline runner's CPU time. OpenCV 4.6 works 8
// pixels at a time with SSE2 and does the rest of each window row one pixel at a time (5 of the 21
// pixels of a default window row), and sets each window up from the pyramid's derivative image,
// 4 bytes a pixel of a frame the tracking core has not touched yet (perf: most of the set-up time
// waits on those loads). Here a row is padded to a multiple of 8 (the padding has zero gradient,
// so it adds nothing), every pixel goes through 8-wide float FMA, and the template's gradients are
// Scharr's on the interpolated 8-bit patch: the same values as interpolating Scharr's derivative
// image, since both are linear filters and commute, from a quarter of the memory. So the pyramid
// needs no derivatives (KltTracker builds them only for OpenCV's tracker).
//
// Conventions (OpenCV's, kept so that min_eig and the stopping rules mean what they meant):
// - gradients are raw Scharr derivatives (32 x gray levels per pixel);
// - the normal matrix A and the right-hand side b carry OpenCV's 2^-20 scale, so min_eig compares
//   with the smaller eigenvalue of A divided by the window's pixel count;
// - epsilon_px stops a level when an update moves the point less than that; an update that undoes
//   the previous one (both components within 0.01 px) is halved and stops the level;
// - a point whose window leaves the bordered image at a coarse level keeps its estimate there; at
//   full resolution it fails.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace mono_msckf {

struct LucasKanadeParams {
  int window_px = 21;        // square window side (odd)
  int max_level = 2;         // coarsest level used (0: full resolution only)
  int max_iterations = 30;   // per level
  double epsilon_px = 0.01;  // stop a level when an update moves the point less than this
  double min_eig = 1e-4;     // OpenCV's minEigThreshold
};

// True when this CPU has AVX2 and FMA (the kernel's only build).
bool lucasKanadeAvailable();

// Tracks prev_px from prev_pyramid to next_pyramid; *next_px holds the initial guesses (same size)
// and receives the results, (*status)[i] = 1 when point i was tracked. Both pyramids are
// cv::buildOpticalFlowPyramid(..., cv::Size(window_px, window_px), levels, with or without
// derivatives) output. Returns false, touching nothing, when the kernel is not available or the
// pyramids do not have that layout (8-bit images with borders of at least window_px): the caller
// then uses cv::calcOpticalFlowPyrLK.
bool trackLucasKanade(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& next_pyramid,
                      const std::vector<cv::Point2f>& prev_px, const LucasKanadeParams& params,
                      std::vector<cv::Point2f>* next_px, std::vector<unsigned char>* status);

}  // namespace mono_msckf
