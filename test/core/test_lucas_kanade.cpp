// Our AVX2 Lucas-Kanade kernel against cv::calcOpticalFlowPyrLK, the algorithm it re-implements:
// rotation warps of a real EuRoC frame (true positions known), the same points through both.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "mono_msckf/core/frontend/detector.h"
#include "mono_msckf/core/frontend/lucas_kanade.h"
#include "mono_msckf/core/frontend/tracker.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

#define MONO_MSCKF_REQUIRE_AVX2()                                                   \
  do {                                                                              \
    if (!lucasKanadeAvailable()) GTEST_SKIP() << "this CPU has no AVX2 + FMA: the kernel is not used"; \
  } while (0)

std::vector<cv::Mat> pyramid(const cv::Mat& gray, int window, int max_level) {
  std::vector<cv::Mat> p;
  cv::buildOpticalFlowPyramid(gray, p, cv::Size(window, window), max_level, true);
  return p;
}

struct Compared {
  int points = 0, status_differs = 0, both = 0, within_005 = 0;
  std::vector<double> diff_px, own_err_px, opencv_err_px;  // errors against the truth, both tracked
};

}  // namespace

TEST(LucasKanade, AgreesWithOpenCvOnRotationWarpsOfARealFrame) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  MONO_MSCKF_REQUIRE_AVX2();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  LucasKanadeParams p;  // the tracker's defaults: 21 px, 3 levels, 30 iterations, 0.01 px
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, p.max_iterations, p.epsilon_px);
  DetectorOptions dopt;
  dopt.max_features = 300;
  GridDetector det(dopt);
  Compared c;
  unsigned seed = 3;
  const Vec3 axes[] = {Vec3(0.1, 1.0, 0.05), Vec3(1.0, 0.2, 0.1), Vec3(0.2, 0.3, 1.0)};
  for (double deg : {0.5, 1.5, 3.0}) {
    for (const Vec3& axis : axes) {
      const Mat3 R = expSO3(axis.normalized() * deg * M_PI / 180.0);
      const cv::Mat dst = test::warpByRotation(frames.images[0], cam, R, 2.0, seed += 2);
      std::vector<cv::Point2f> pts;
      det.detect(frames.images[0], {}, &pts);
      const std::vector<cv::Mat> p0 = pyramid(frames.images[0], p.window_px, p.max_level);
      const std::vector<cv::Mat> p1 = pyramid(dst, p.window_px, p.max_level);
      std::vector<cv::Point2f> own = pts, ocv = pts;  // unseeded: start where the point was
      std::vector<unsigned char> own_ok, ocv_ok;
      std::vector<float> err;
      ASSERT_TRUE(trackLucasKanade(p0, p1, pts, p, &own, &own_ok));
      cv::calcOpticalFlowPyrLK(p0, p1, pts, ocv, ocv_ok, err, cv::Size(p.window_px, p.window_px), p.max_level, crit,
                               cv::OPTFLOW_USE_INITIAL_FLOW, p.min_eig);
      for (std::size_t i = 0; i < pts.size(); ++i) {
        ++c.points;
        if ((own_ok[i] != 0) != (ocv_ok[i] != 0)) ++c.status_differs;
        if (!own_ok[i] || !ocv_ok[i]) continue;
        ++c.both;
        const double d = std::hypot(own[i].x - ocv[i].x, own[i].y - ocv[i].y);
        c.diff_px.push_back(d);
        c.within_005 += d <= 0.05;
        cv::Point2f truth;
        if (!test::trueWarpedPosition(cam, R, pts[i], &truth)) continue;
        c.own_err_px.push_back(std::hypot(own[i].x - truth.x, own[i].y - truth.y));
        c.opencv_err_px.push_back(std::hypot(ocv[i].x - truth.x, ocv[i].y - truth.y));
      }
    }
  }
  auto count_within = [](const std::vector<double>& v, double t) {
    int n = 0;
    for (double x : v) n += x < t;
    return n;
  };
  const int own_good = count_within(c.own_err_px, 1.0), ocv_good = count_within(c.opencv_err_px, 1.0);
  std::printf(
      "[measured] %d points: status differs on %d; of %d tracked by both, %d (%.2f %%) within 0.05 px of OpenCV, "
      "difference median %.5f px p99 %.4f px; error against the truth median %.4f / %.4f px (own / OpenCV), within "
      "1 px %d / %d\n",
      c.points, c.status_differs, c.both, c.within_005, 100.0 * c.within_005 / c.both, test::percentile(c.diff_px, 0.5),
      test::percentile(c.diff_px, 0.99), test::percentile(c.own_err_px, 0.5), test::percentile(c.opencv_err_px, 0.5),
      own_good, ocv_good);
  ASSERT_GT(c.both, 1500);
  EXPECT_LE(c.status_differs, c.points / 100);
  EXPECT_GE(c.within_005, static_cast<int>(0.98 * c.both));
  EXPECT_LT(test::percentile(c.diff_px, 0.5), 0.002);
  // The same accuracy against the true positions: float instead of OpenCV's 1/32-gray fixed point.
  EXPECT_LT(test::percentile(c.own_err_px, 0.5), 1.05 * test::percentile(c.opencv_err_px, 0.5) + 0.002);
  EXPECT_GE(own_good, ocv_good - c.both / 200);
}

TEST(LucasKanade, PointsAtAndBeyondTheEdgesAreHandled) {
  MONO_MSCKF_REQUIRE_AVX2();
  cv::Mat img(480, 752, CV_8UC1);
  cv::RNG rng(5);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  cv::Mat shifted;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 0.4, 0, 1, -0.3);  // content moves by (+0.4, -0.3) px
  cv::warpAffine(img, shifted, M, img.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  LucasKanadeParams p;
  const std::vector<cv::Mat> p0 = pyramid(img, p.window_px, p.max_level), p1 = pyramid(shifted, p.window_px, p.max_level);
  // Inside, on the edges and corners (the window reads the pyramid's border), and far outside.
  const std::vector<cv::Point2f> pts = {{376, 240}, {0, 0},      {751, 479}, {0, 479},  {751, 0},
                                        {-15, 200}, {770, 200},  {300, -25}, {300, 505}, {-1e4f, 3e4f},
                                        {2e9f, 1},  {1e12f, -1e12f}, {NAN, 3}};
  std::vector<cv::Point2f> out = pts;
  std::vector<unsigned char> ok;
  ASSERT_TRUE(trackLucasKanade(p0, p1, pts, p, &out, &ok));
  ASSERT_EQ(ok.size(), pts.size());
  EXPECT_TRUE(ok[0]);
  EXPECT_NEAR(out[0].x, 376.4, 0.02);
  EXPECT_NEAR(out[0].y, 239.7, 0.02);
  for (std::size_t i = 9; i < pts.size(); ++i) EXPECT_FALSE(ok[i]) << "point " << i << " far outside";
  // An initial guess far off or not finite fails the point too.
  std::vector<cv::Point2f> wild(3, cv::Point2f(376, 240));
  const std::vector<cv::Point2f> guesses = {{NAN, 240}, {376, 1e12f}, {-3e9f, 240}};
  std::vector<unsigned char> wild_ok;
  std::vector<cv::Point2f> wild_out = guesses;
  ASSERT_TRUE(trackLucasKanade(p0, p1, wild, p, &wild_out, &wild_ok));
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(wild_ok[static_cast<std::size_t>(i)]) << "guess " << i;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (ok[i]) {
      EXPECT_TRUE(std::isfinite(out[i].x) && std::isfinite(out[i].y)) << "point " << i;
    }
  }
}

TEST(LucasKanade, RefusesPyramidsWithoutBorders) {
  cv::Mat img(120, 160, CV_8UC1, cv::Scalar(0));
  cv::circle(img, cv::Point(80, 60), 20, cv::Scalar(255), -1);
  LucasKanadeParams p;
  const std::vector<cv::Point2f> pts = {{60, 60}};
  std::vector<cv::Point2f> out = pts;
  std::vector<unsigned char> ok;
  // Built for a smaller window: the border is too narrow for 21 px.
  const std::vector<cv::Mat> small = pyramid(img, 11, p.max_level);
  EXPECT_FALSE(trackLucasKanade(small, small, pts, p, &out, &ok));
  // Not a pyramid with borders at all.
  const std::vector<cv::Mat> bare = {img};
  EXPECT_FALSE(trackLucasKanade(bare, bare, pts, p, &out, &ok));
  EXPECT_EQ(out[0], pts[0]);  // untouched
  EXPECT_TRUE(ok.empty());
}

// The kernel takes its gradients from the image patch: a pyramid without derivative images gives
// the same tracks as one with them (which OpenCV's tracker reads).
TEST(LucasKanade, PyramidDerivativesAreNotNeeded) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  MONO_MSCKF_REQUIRE_AVX2();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  const cv::Mat dst =
      test::warpByRotation(frames.images[0], cam, expSO3(Vec3(0.2, 1.0, 0.1).normalized() * 0.03), 2.0, 9);
  LucasKanadeParams p;
  std::vector<cv::Point2f> pts;
  GridDetector{DetectorOptions()}.detect(frames.images[0], {}, &pts);
  std::vector<cv::Point2f> with = pts, without = pts;
  std::vector<unsigned char> ok_with, ok_without;
  std::vector<cv::Mat> p0, p1;
  cv::buildOpticalFlowPyramid(frames.images[0], p0, cv::Size(p.window_px, p.window_px), p.max_level, false);
  cv::buildOpticalFlowPyramid(dst, p1, cv::Size(p.window_px, p.window_px), p.max_level, false);
  ASSERT_EQ(p0.size(), static_cast<std::size_t>(p.max_level + 1));
  ASSERT_TRUE(trackLucasKanade(p0, p1, pts, p, &without, &ok_without));
  ASSERT_TRUE(trackLucasKanade(pyramid(frames.images[0], p.window_px, p.max_level),
                               pyramid(dst, p.window_px, p.max_level), pts, p, &with, &ok_with));
  int tracked = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(ok_with[i], ok_without[i]) << "point " << i;
    if (!ok_with[i]) continue;
    ++tracked;
    EXPECT_EQ(with[i], without[i]) << "point " << i;
  }
  EXPECT_GT(tracked, static_cast<int>(pts.size()) * 9 / 10);
}

TEST(KltTracker, OwnKernelKeepsWhatOpenCvKeepsOnRotationWarps) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  MONO_MSCKF_REQUIRE_AVX2();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  KltOptions own_opt, ocv_opt;
  ocv_opt.opencv_lk = true;
  const KltTracker own(own_opt), ocv(ocv_opt);
  GridDetector det{DetectorOptions()};
  int kept[2] = {0, 0}, correct[2] = {0, 0}, agree = 0, both = 0;
  unsigned seed = 11;
  for (double deg : {1.0, 2.5}) {
    for (const Vec3& axis : {Vec3(0.3, 1.0, 0.1), Vec3(1.0, -0.3, 0.2)}) {
      const Mat3 R = expSO3(axis.normalized() * deg * M_PI / 180.0);
      const cv::Mat dst = test::warpByRotation(frames.images[0], cam, R, 2.0, seed += 2);
      std::vector<cv::Point2f> pts, pred;
      det.detect(frames.images[0], {}, &pts);
      predictWithRotation(cam, R, pts, &pred);
      std::vector<cv::Mat> p0, p1;
      own.buildPyramid(frames.images[0], &p0);
      own.buildPyramid(dst, &p1);
      std::vector<cv::Point2f> out[2];
      std::vector<unsigned char> ok[2];
      own.track(p0, p1, dst.size(), pts, &pred, &out[0], &ok[0]);
      ocv.track(p0, p1, dst.size(), pts, &pred, &out[1], &ok[1]);
      for (std::size_t i = 0; i < pts.size(); ++i) {
        cv::Point2f truth;
        const bool has_truth = test::trueWarpedPosition(cam, R, pts[i], &truth);
        for (int k = 0; k < 2; ++k) {
          if (!ok[k][i]) continue;
          ++kept[k];
          if (has_truth && std::hypot(out[k][i].x - truth.x, out[k][i].y - truth.y) < 1.0) ++correct[k];
        }
        if (ok[0][i] && ok[1][i]) {
          ++both;
          agree += std::hypot(out[0][i].x - out[1][i].x, out[0][i].y - out[1][i].y) <= 0.05;
        }
      }
    }
  }
  std::printf("[measured] tracker with the own kernel / OpenCV: kept %d / %d, within 1 px of the truth %d / %d; "
              "%d of %d kept by both within 0.05 px\n",
              kept[0], kept[1], correct[0], correct[1], agree, both);
  ASSERT_GT(both, 300);
  EXPECT_GE(agree, static_cast<int>(0.98 * both));
  EXPECT_NEAR(kept[0], kept[1], 0.01 * kept[1] + 2);
  EXPECT_GE(correct[0], correct[1] - (kept[1] / 100 + 2));
}
