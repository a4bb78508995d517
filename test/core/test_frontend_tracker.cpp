// KLT on real texture with known motion: a real EuRoC frame warped by pure rotations (the true
// position of every pixel is known), plus image noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "mono_msckf/core/frontend/detector.h"
#include "mono_msckf/core/frontend/tracker.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

struct TrackStats {
  std::vector<double> errors_px;  // of the tracks KLT reported as good
  int evaluated = 0;              // points whose true position is well inside the warped view
  int tracked = 0;                // reported good
  int correct = 0;                // reported good and within 1 px of the truth
};

cv::Mat addNoise(const cv::Mat& img, double sigma, unsigned seed) {
  cv::Mat noise(img.size(), CV_32FC1), f, out;
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  img.convertTo(f, CV_32FC1);
  f += noise;
  f.convertTo(out, CV_8UC1);
  return out;
}

// fine_first: every seed is marked trusted (KltTracker::track); klt_stats: the tracker's stats.
TrackStats trackWarp(const cv::Mat& base, const CameraModel& cam, const Mat3& R_c0_c1, bool seeded,
                     const KltOptions& kopt, unsigned seed, bool fine_first = false, KltStats* klt_stats = nullptr) {
  const cv::Mat src = addNoise(base, 2.0, seed);
  cv::Mat valid;
  const cv::Mat dst = test::warpByRotation(base, cam, R_c0_c1, 2.0, seed + 1, &valid);
  cv::erode(valid, valid, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(31, 31)));
  DetectorOptions dopt;
  dopt.max_features = 300;
  GridDetector det(dopt);
  std::vector<cv::Point2f> pts;
  det.detect(src, {}, &pts);
  KltTracker klt(kopt);
  std::vector<cv::Mat> p0, p1;
  klt.buildPyramid(src, &p0);
  klt.buildPyramid(dst, &p1);
  std::vector<cv::Point2f> pred, out;
  predictWithRotation(cam, R_c0_c1, pts, &pred);
  std::vector<unsigned char> ok;
  const std::vector<unsigned char> trusted(pts.size(), 1);
  klt.track(p0, p1, dst.size(), pts, seeded ? &pred : nullptr, &out, &ok, fine_first ? &trusted : nullptr);
  if (klt_stats) *klt_stats = klt.lastStats();
  TrackStats s;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    cv::Point2f truth;
    if (!test::trueWarpedPosition(cam, R_c0_c1, pts[i], &truth)) continue;
    if (!valid.at<unsigned char>(cvRound(truth.y), cvRound(truth.x))) continue;
    ++s.evaluated;
    if (!ok[i]) continue;
    ++s.tracked;
    const double e = std::hypot(out[i].x - truth.x, out[i].y - truth.y);
    s.errors_px.push_back(e);
    s.correct += e < 1.0;
  }
  return s;
}

}  // namespace

TEST(KltTracker, SubPixelAccuracyOnRotationWarpsOfARealFrame) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  const KltOptions kopt;
  const Vec3 axes[] = {Vec3(0.1, 1.0, 0.05), Vec3(1.0, 0.2, 0.1), Vec3(0.2, 0.3, 1.0), Vec3(0.6, -0.7, 0.4)};
  for (bool seeded : {true, false}) {
    std::vector<double> all;
    int evaluated = 0, tracked = 0;
    for (double deg : {0.5, 1.0, 2.0, 3.0}) {
      std::vector<double> errs;
      int ev = 0, tr = 0;
      unsigned seed = 7;
      for (const Vec3& axis : axes) {
        const Mat3 R = expSO3(axis.normalized() * deg * M_PI / 180.0);
        const TrackStats s = trackWarp(frames.images[0], cam, R, seeded, kopt, seed += 2);
        errs.insert(errs.end(), s.errors_px.begin(), s.errors_px.end());
        ev += s.evaluated;
        tr += s.tracked;
      }
      std::printf("[measured] %s KLT, %.1f deg: %d/%d tracked, error median %.3f px, p95 %.3f px, max %.2f px\n",
                  seeded ? "gyro-seeded" : "unseeded", deg, tr, ev, test::percentile(errs, 0.5),
                  test::percentile(errs, 0.95), test::percentile(errs, 1.0));
      all.insert(all.end(), errs.begin(), errs.end());
      evaluated += ev;
      tracked += tr;
    }
    const double med = test::percentile(all, 0.5), p95 = test::percentile(all, 0.95);
    std::printf("[measured] %s KLT, 0.5-3 deg overall: %d/%d tracked (%.1f%%), median %.3f px, p95 %.3f px\n",
                seeded ? "gyro-seeded" : "unseeded", tracked, evaluated, 100.0 * tracked / evaluated, med, p95);
    if (seeded) {  // the front-end's configuration; the unseeded figures are printed for comparison
      EXPECT_LT(med, 0.1);
      EXPECT_LT(p95, 0.5);
      EXPECT_GT(tracked, evaluated * 85 / 100);
    }
  }
}

TEST(KltTracker, GyroSeedTracksAFiveDegreeRotationThatUnseededLoses) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  const KltOptions kopt;  // defaults: 21 px window, 3 levels
  const Vec3 axes[] = {Vec3(0.1, 1.0, 0.05), Vec3(1.0, 0.2, 0.1), Vec3(0.6, -0.7, 0.3)};
  int ev_s = 0, ok_s = 0, ev_u = 0, ok_u = 0;
  std::vector<double> err_s;
  unsigned seed = 100;
  for (const Vec3& axis : axes) {
    const Mat3 R = expSO3(axis.normalized() * 5.0 * M_PI / 180.0);
    const TrackStats s = trackWarp(frames.images[0], cam, R, true, kopt, seed += 2);
    const TrackStats u = trackWarp(frames.images[0], cam, R, false, kopt, seed);
    ev_s += s.evaluated;
    ok_s += s.correct;
    ev_u += u.evaluated;
    ok_u += u.correct;
    err_s.insert(err_s.end(), s.errors_px.begin(), s.errors_px.end());
  }
  const double share_s = static_cast<double>(ok_s) / ev_s, share_u = static_cast<double>(ok_u) / ev_u;
  std::printf("[measured] 5 deg rotation: gyro-seeded KLT tracks %.1f%% correctly (median error %.3f px), "
              "unseeded %.1f%%\n",
              100.0 * share_s, test::percentile(err_s, 0.5), 100.0 * share_u);
  EXPECT_GT(share_s, 0.85);
  EXPECT_LT(share_u, 0.6);
  EXPECT_GT(share_s - share_u, 0.3);
}

// The backward check through only the levels a point's forward correction needs (fb_basin_px) must
// keep the correct tracks the full check keeps, with no larger share of wrong ones among those it
// keeps. Unseeded, the corrections are the whole rotation flow (up to ~25 px at 3 deg), so every
// level count is exercised.
TEST(KltTracker, LevelLimitedBackwardCheckKeepsWhatTheFullCheckKeeps) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  KltOptions full, limited;
  full.fb_basin_px = 0.0;
  limited.fb_basin_px = KltOptions().fb_basin_px;
  ASSERT_GT(limited.fb_basin_px, 0.0) << "the default is the level-limited check";
  const Vec3 axes[] = {Vec3(0.1, 1.0, 0.05), Vec3(1.0, 0.2, 0.1), Vec3(0.6, -0.7, 0.3)};
  int correct_full = 0, wrong_full = 0, correct_limited = 0, wrong_limited = 0;
  unsigned seed = 300;
  for (bool seeded : {true, false}) {
    for (double deg : {0.5, 1.5, 3.0}) {
      for (const Vec3& axis : axes) {
        const Mat3 R = expSO3(axis.normalized() * deg * M_PI / 180.0);
        seed += 2;
        const TrackStats f = trackWarp(frames.images[0], cam, R, seeded, full, seed);
        const TrackStats l = trackWarp(frames.images[0], cam, R, seeded, limited, seed);
        correct_full += f.correct;
        wrong_full += f.tracked - f.correct;
        correct_limited += l.correct;
        wrong_limited += l.tracked - l.correct;
      }
    }
  }
  std::printf("[measured] backward check through all levels: %d correct, %d wrong kept; through the levels "
              "needed (fb_basin_px %.1f): %d correct, %d wrong kept\n",
              correct_full, wrong_full, limited.fb_basin_px, correct_limited, wrong_limited);
  EXPECT_GE(correct_limited, correct_full * 99 / 100);
  const double wrong_share_full = static_cast<double>(wrong_full) / (correct_full + wrong_full);
  const double wrong_share_limited = static_cast<double>(wrong_limited) / (correct_limited + wrong_limited);
  EXPECT_LE(wrong_share_limited, 1.1 * wrong_share_full);
}

// Trusted seeds go forward at full resolution first (forward_basin_px): seeded by the rotation,
// the tracks must be as correct as through the whole pyramid, and most points must skip it.
TEST(KltTracker, FineFirstForwardPassKeepsWhatTheFullPyramidKeeps) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  const KltOptions kopt;
  ASSERT_GT(kopt.forward_basin_px, 0.0) << "the default passes trusted seeds at full resolution first";
  const Vec3 axes[] = {Vec3(0.1, 1.0, 0.05), Vec3(1.0, 0.2, 0.1), Vec3(0.6, -0.7, 0.3)};
  int correct_full = 0, wrong_full = 0, correct_fine = 0, wrong_fine = 0, points = 0, full_pyramid = 0;
  std::vector<double> err_full, err_fine;
  unsigned seed = 500;
  for (double deg : {0.5, 1.5, 3.0}) {
    for (const Vec3& axis : axes) {
      const Mat3 R = expSO3(axis.normalized() * deg * M_PI / 180.0);
      seed += 2;
      const TrackStats f = trackWarp(frames.images[0], cam, R, true, kopt, seed);
      KltStats klt;
      const TrackStats l = trackWarp(frames.images[0], cam, R, true, kopt, seed, true, &klt);
      correct_full += f.correct;
      wrong_full += f.tracked - f.correct;
      correct_fine += l.correct;
      wrong_fine += l.tracked - l.correct;
      err_full.insert(err_full.end(), f.errors_px.begin(), f.errors_px.end());
      err_fine.insert(err_fine.end(), l.errors_px.begin(), l.errors_px.end());
      points += klt.points;
      full_pyramid += klt.forward_full_pyramid;
    }
  }
  std::printf("[measured] gyro-seeded forward pass through the whole pyramid: %d correct, %d wrong kept (median "
              "error %.3f px); full resolution first: %d correct, %d wrong kept (median %.3f px), %d of %d points "
              "through the pyramid again\n",
              correct_full, wrong_full, test::percentile(err_full, 0.5), correct_fine, wrong_fine,
              test::percentile(err_fine, 0.5), full_pyramid, points);
  EXPECT_GE(correct_fine, correct_full * 99 / 100);
  const double wrong_share_full = static_cast<double>(wrong_full) / (correct_full + wrong_full);
  const double wrong_share_fine = static_cast<double>(wrong_fine) / (correct_fine + wrong_fine);
  EXPECT_LE(wrong_share_fine, 1.1 * wrong_share_full + 1e-3);
  EXPECT_LE(test::percentile(err_fine, 0.5), test::percentile(err_full, 0.5) + 0.01);
  EXPECT_LT(full_pyramid, points / 4);
}
