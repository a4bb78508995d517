// Anchor refinement on real texture with known motion: a real EuRoC frame zoomed a little more each
// frame about the principal point (the image motion of a camera moving toward a wall), shifted, with
// a changing gain and image noise. The true position of every tracked point is known, so the drift
// of frame-to-frame KLT and what the refinement leaves of it are measured directly.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "mono_msckf/core/frontend/anchor_refiner.h"
#include "mono_msckf/core/frontend/detector.h"
#include "mono_msckf/core/frontend/frontend.h"
#include "mono_msckf/core/frontend/tracker.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

constexpr int kFrames = 21;

// Frame k maps a base-image point p to M_k p: a zoom by 1.012^k about (cx, cy) and a shift of
// (0.4 k, -0.3 k) px.
cv::Matx23d zoomMap(int k, double cx, double cy) {
  const double s = std::pow(1.012, k);
  return cv::Matx23d(s, 0, cx - s * cx + 0.4 * k, 0, s, cy - s * cy - 0.3 * k);
}

cv::Point2f apply(const cv::Matx23d& M, const cv::Point2f& p) {
  return cv::Point2f(static_cast<float>(M(0, 0) * p.x + M(0, 1) * p.y + M(0, 2)),
                     static_cast<float>(M(1, 0) * p.x + M(1, 1) * p.y + M(1, 2)));
}

struct ZoomSequence {
  std::vector<cv::Mat> frames;
  std::vector<cv::Matx23d> maps;
};

ZoomSequence makeZoomSequence(const cv::Mat& base, double cx, double cy) {
  ZoomSequence seq;
  cv::RNG rng(4242);
  for (int k = 0; k < kFrames; ++k) {
    const cv::Matx23d M = zoomMap(k, cx, cy);
    cv::Mat warped, f, noise(base.size(), CV_32FC1), out;
    cv::warpAffine(base, warped, cv::Mat(M), base.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    warped.convertTo(f, CV_32FC1);
    const double gain = 1.0 + 0.08 * std::sin(0.9 * k);  // exposure changes the anchor must ignore
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.5);
    f = f * gain + 4.0 * std::cos(0.7 * k) + noise;
    f.convertTo(out, CV_8UC1);
    seq.frames.push_back(out);
    seq.maps.push_back(M);
  }
  return seq;
}

// Whether a base-image point stays well inside the view until the last frame.
bool staysInView(const ZoomSequence& seq, const cv::Point2f& p) {
  const cv::Point2f q = apply(seq.maps.back(), p);
  const cv::Size sz = seq.frames.back().size();
  return q.x > 30 && q.y > 30 && q.x < sz.width - 30 && q.y < sz.height - 30;
}

double median(std::vector<double> v) { return test::percentile(std::move(v), 0.5); }

}  // namespace

TEST(AnchorRefiner, RemovesTheDriftOfKltUnderZoom) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_FALSE(frames.images.empty());
  const CameraModel cam = test::eurocCalibration().cameraModel();
  const ZoomSequence seq = makeZoomSequence(frames.images[0], cam.cx(), cam.cy());

  DetectorOptions dopt;
  dopt.max_features = 200;
  GridDetector det(dopt);
  std::vector<cv::Point2f> p0;
  std::vector<cv::Point2f> detected;
  det.detect(seq.frames[0], {}, &detected);
  for (const cv::Point2f& p : detected)
    if (staysInView(seq, p)) p0.push_back(p);
  ASSERT_GT(p0.size(), 80u);

  const KltOptions kopt;
  KltTracker klt(kopt);
  AnchorRefiner refiner{AnchorOptions()};
  const std::size_t n = p0.size();
  std::vector<AnchorPatch> anchors(n);
  // Each path keeps its own tracks: plain KLT losing a point must not end the refined track of it.
  std::vector<unsigned char> alive_plain(n, 1), alive_ref(n, 1);
  for (std::size_t i = 0; i < n; ++i) alive_ref[i] = refiner.anchor(seq.frames[0], p0[i], &anchors[i]);
  std::vector<cv::Point2f> plain = p0, refined = p0;
  std::vector<cv::Mat> pyr_prev, pyr_cur;
  klt.buildPyramid(seq.frames[0], &pyr_prev);
  int refused = 0, refinements = 0;
  for (int k = 1; k < kFrames; ++k) {
    klt.buildPyramid(seq.frames[k], &pyr_cur);
    std::vector<cv::Point2f> out_plain, out_ref;
    std::vector<unsigned char> ok_plain, ok_ref;
    klt.track(pyr_prev, pyr_cur, seq.frames[k].size(), plain, nullptr, &out_plain, &ok_plain);
    klt.track(pyr_prev, pyr_cur, seq.frames[k].size(), refined, nullptr, &out_ref, &ok_ref);
    for (std::size_t i = 0; i < n; ++i) {
      alive_plain[i] = alive_plain[i] && ok_plain[i];
      if (alive_plain[i]) plain[i] = out_plain[i];
      alive_ref[i] = alive_ref[i] && ok_ref[i];
      if (!alive_ref[i]) continue;
      const AnchorRefiner::Result r = refiner.refine(seq.frames[k], out_ref[i], &anchors[i], &refined[i]);
      ++refinements;
      if (r == AnchorRefiner::Result::kRefused) ++refused;
      if (r != AnchorRefiner::Result::kRefined) refiner.anchor(seq.frames[k], refined[i], &anchors[i]);
    }
    std::swap(pyr_prev, pyr_cur);
  }
  std::vector<double> e_plain, e_ref;
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Point2f truth = apply(seq.maps[kFrames - 1], p0[i]);
    if (alive_plain[i]) e_plain.push_back(std::hypot(plain[i].x - truth.x, plain[i].y - truth.y));
    if (alive_ref[i]) e_ref.push_back(std::hypot(refined[i].x - truth.x, refined[i].y - truth.y));
  }
  std::printf("of %zu tracks after %d frames: %zu plain KLT tracks alive, %zu refined\n", n, kFrames - 1,
              e_plain.size(), e_ref.size());
  // The forward-backward check ends many tracks of this sequence (27 % zoom with +-8 % exposure
  // changes): of 112, 61 refined tracks survive with the 21 px KLT window (53 with 15 px); without
  // the check 97 survive with a p90 error of 78 px, so the ended ones were wrong.
  ASSERT_GT(e_ref.size(), n / 2);
  const double m_plain = median(e_plain), m_ref = median(e_ref);
  const double p90_plain = test::percentile(e_plain, 0.9), p90_ref = test::percentile(e_ref, 0.9);
  std::printf("after %d frames (zoom %.3f), %zu tracks: plain KLT median %.3f px p90 %.3f | anchored median %.3f "
              "p90 %.3f; %d of %d refinements refused\n",
              kFrames - 1, std::pow(1.012, kFrames - 1), e_ref.size(), m_plain, p90_plain, m_ref, p90_ref, refused,
              refinements);
  EXPECT_LT(m_ref, 0.06);
  EXPECT_LT(p90_ref, 0.2);
  EXPECT_LT(m_ref, 0.5 * m_plain);  // the drift this removes is there to remove
  EXPECT_LT(refused, refinements / 20);
}

TEST(AnchorRefiner, RefusesAPatchThatIsNoLongerThere) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_FALSE(frames.images.empty());
  const cv::Mat& img = frames.images[0];
  DetectorOptions dopt;
  dopt.max_features = 60;
  GridDetector det(dopt);
  std::vector<cv::Point2f> pts;
  det.detect(img, {}, &pts);
  ASSERT_GT(pts.size(), 30u);
  AnchorRefiner refiner{AnchorOptions()};
  int same_refined = 0, occluded_refused = 0, anchored = 0;
  for (const cv::Point2f& p : pts) {
    AnchorPatch patch;
    if (!refiner.anchor(img, p, &patch)) continue;
    ++anchored;
    AnchorPatch copy = patch;
    cv::Point2f out;
    // The same image, started 0.7 px off: refined back onto the anchor.
    const cv::Point2f start(p.x + 0.5f, p.y - 0.5f);
    if (refiner.refine(img, start, &copy, &out) == AnchorRefiner::Result::kRefined &&
        std::hypot(out.x - p.x, out.y - p.y) < 0.02)
      ++same_refined;
    // The patch covered by a flat-gray occluder with a bright bar (another object in front).
    cv::Mat occluded = img.clone();
    const cv::Rect box(cvRound(p.x) - 14, cvRound(p.y) - 14, 29, 29);
    const cv::Rect inside = box & cv::Rect(0, 0, img.cols, img.rows);
    occluded(inside).setTo(90);
    cv::line(occluded, cv::Point(inside.x, inside.y + 5), cv::Point(inside.x + inside.width, inside.y + 20), 220, 3);
    copy = patch;
    if (refiner.refine(occluded, p, &copy, &out) == AnchorRefiner::Result::kRefused) ++occluded_refused;
  }
  ASSERT_GT(anchored, 25);
  EXPECT_GE(same_refined, anchored * 95 / 100);
  EXPECT_EQ(occluded_refused, anchored);
}

TEST(Frontend, AnchorRefinementKeepsZoomedTracksOnTheirPoints) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_FALSE(frames.images.empty());
  const CameraCalibration calib = test::eurocCalibration();
  const CameraModel cam = calib.cameraModel();
  const ZoomSequence seq = makeZoomSequence(frames.images[0], cam.cx(), cam.cy());
  double medians[2];
  for (int on = 0; on < 2; ++on) {
    FrontendOptions opt;
    opt.use_gyro_prediction = false;
    opt.anchor.enabled = on == 1;
    Frontend fe(cam, calib.extrinsics, opt);
    std::map<std::uint64_t, cv::Point2f> first;
    FeatureFrame out;
    for (int k = 0; k < kFrames; ++k) {
      ASSERT_TRUE(fe.process(seq.frames[k], 0.05 * k, &out, nullptr));
      if (k == 0)
        for (const auto& f : out.features)
          if (staysInView(seq, cv::Point2f(f.px.x(), f.px.y()))) first[f.id] = cv::Point2f(f.px.x(), f.px.y());
    }
    std::vector<double> e;
    for (const auto& f : out.features) {
      const auto it = first.find(f.id);
      if (it == first.end()) continue;
      const cv::Point2f truth = apply(seq.maps[kFrames - 1], it->second);
      e.push_back(std::hypot(f.px.x() - truth.x, f.px.y() - truth.y));
    }
    ASSERT_GT(e.size(), first.size() / 3) << "anchor " << on;
    medians[on] = median(e);
    std::printf("front-end, anchor refinement %s: %zu of %zu tracks after %d frames, median error %.3f px, p90 %.3f\n",
                on ? "on " : "off", e.size(), first.size(), kFrames - 1, medians[on], test::percentile(e, 0.9));
  }
  EXPECT_LT(medians[1], 0.06);
  EXPECT_LT(medians[1], 0.5 * medians[0]);
}

// The AVX2 kernels (taken on a bordered view, as the front-end passes the KLT pyramid's full
// resolution) against SSE2 (the plain image) on the same tracks of the zoom sequence.
TEST(AnchorRefiner, Avx2AndSse2RefineAlike) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_FALSE(frames.images.empty());
  const CameraModel cam = test::eurocCalibration().cameraModel();
  const ZoomSequence seq = makeZoomSequence(frames.images[0], cam.cx(), cam.cy());
  AnchorRefiner refiner{AnchorOptions()};
  std::vector<cv::Point2f> p0;
  GridDetector{DetectorOptions()}.detect(seq.frames[0], {}, &p0);
  std::vector<AnchorPatch> anchors(p0.size());
  for (std::size_t i = 0; i < p0.size(); ++i) refiner.anchor(seq.frames[0], p0[i], &anchors[i]);
  int compared = 0, same_result = 0, refined = 0;
  double max_diff = 0.0;
  bool avx2_used = false;
  for (int k = 1; k < kFrames; k += 4) {
    cv::Mat bordered;
    cv::copyMakeBorder(seq.frames[k], bordered, 21, 21, 21, 21, cv::BORDER_REFLECT_101);
    const cv::Mat view = bordered(cv::Rect(21, 21, seq.frames[k].cols, seq.frames[k].rows));
    EXPECT_FALSE(AnchorRefiner::usesAvx2(seq.frames[k]));
    avx2_used = AnchorRefiner::usesAvx2(view);
    for (std::size_t i = 0; i < p0.size(); ++i) {
      if (!anchors[i].valid) continue;
      // The true position moved 0.5 px off: the refinement has work to do.
      const cv::Point2f start = apply(seq.maps[static_cast<std::size_t>(k)], p0[i]) + cv::Point2f(0.5f, -0.3f);
      AnchorPatch a = anchors[i], b = anchors[i];
      cv::Point2f pa, pb;
      const AnchorRefiner::Result ra = refiner.refine(seq.frames[k], start, &a, &pa);
      const AnchorRefiner::Result rb = refiner.refine(view, start, &b, &pb);
      ++compared;
      if (ra != rb) continue;
      ++same_result;
      if (ra == AnchorRefiner::Result::kRefused) continue;
      ++refined;
      max_diff = std::max(max_diff, static_cast<double>(std::hypot(pa.x - pb.x, pa.y - pb.y)));
    }
  }
  if (!avx2_used) GTEST_SKIP() << "this CPU has no AVX2 + FMA: both runs took SSE2";
  std::printf("[measured] %d refinements: same outcome %d, %d refined, largest difference %.5f px\n", compared,
              same_result, refined, max_diff);
  ASSERT_GT(refined, 200);
  EXPECT_GE(same_result, compared - compared / 200);
  EXPECT_LT(max_diff, 0.005);
}
