// ORB-descriptor gate, as the paper's experiment (section 5): true pairs (known rotation warps of real
// EuRoC frames, KLT tracks between adjacent real frames) against wrong pairs (a true list in reversed
// order, random 5-30 px shifts). Prints the measured peaks and spreads next to the paper's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "mono_msckf/core/frontend/detector.h"
#include "mono_msckf/core/frontend/orb_gate.h"
#include "support/frontend_orb_pairs.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

double keptShare(const std::vector<int>& d, const OrbGateOptions& o) {
  std::size_t kept = 0;
  for (int v : d) kept += classifyOrbDistance(v, o) != GateDecision::kOutlier;
  return d.empty() ? 0.0 : static_cast<double>(kept) / d.size();
}

void printStats(const char* name, const test::DistanceStats& s) {
  std::printf("[measured] %-28s n=%5zu  peak %6.1f  mean %6.1f  std %5.1f\n", name, s.n, s.mode, s.mean, s.stddev);
}

}  // namespace

TEST(OrbGate, ClassifiesLikeThePaper) {
  OrbGateOptions o;
  o.matched_peak = 18.5;  // the paper's values
  o.matched_sigma = 12.0;
  o.unmatched_peak = 124.7;
  o.unmatched_sigma = 21.8;
  EXPECT_EQ(classifyOrbDistance(0, o), GateDecision::kInlier);
  EXPECT_EQ(classifyOrbDistance(18, o), GateDecision::kInlier);
  EXPECT_EQ(classifyOrbDistance(19, o), GateDecision::kAmbiguousInlier);
  EXPECT_EQ(classifyOrbDistance(125, o), GateDecision::kOutlier);
  EXPECT_EQ(classifyOrbDistance(256, o), GateDecision::kOutlier);
  // The Mahalanobis boundary: (d - 18.5)/s_m = (124.7 - d)/21.8.
  const double boundary = (o.matched_peak * o.unmatched_sigma + o.unmatched_peak * o.matched_sigma) /
                          (o.matched_sigma + o.unmatched_sigma);
  EXPECT_EQ(classifyOrbDistance(static_cast<int>(std::floor(boundary - 0.5)), o), GateDecision::kAmbiguousInlier);
  EXPECT_EQ(classifyOrbDistance(static_cast<int>(std::ceil(boundary + 0.5)), o), GateDecision::kOutlier);
  std::printf("[measured] gate boundary with the default spreads: %.1f\n", boundary);
  EXPECT_EQ(o.validate(), "");
  o.unmatched_peak = 10.0;
  EXPECT_NE(o.validate(), "");
}

TEST(OrbExtractor, DeterministicPatternAndSameDescriptorForSamePatch) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  OrbExtractor a, b;
  ASSERT_EQ(a.pattern().size(), 256u);
  EXPECT_EQ(a.pattern(), b.pattern());
  for (const auto& p : a.pattern()) {
    EXPECT_LE(p[0] * p[0] + p[1] * p[1], 14 * 14);
    EXPECT_LE(p[2] * p[2] + p[3] * p[3], 14 * 14);
  }
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  a.prepare(frames.images[0]);
  // A shifted copy of the image: the descriptor of a shifted point is the same.
  cv::Mat shifted;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 7, 0, 1, -4);
  cv::warpAffine(frames.images[0], shifted, M, frames.images[0].size());
  b.prepare(shifted);
  int same = 0, total = 0;
  for (int y = 60; y < 420; y += 40)
    for (int x = 60; x < 690; x += 40) {
      OrbDescriptor d0, d1;
      ASSERT_TRUE(a.compute(cv::Point2f(x, y), &d0));
      ASSERT_TRUE(b.compute(cv::Point2f(x + 7, y - 4), &d1));
      same += hammingDistance(d0, d1) == 0;
      ++total;
    }
  EXPECT_EQ(same, total);
  OrbDescriptor d;
  EXPECT_TRUE(a.compute(cv::Point2f(0, 0), &d));       // edge: padded
  EXPECT_TRUE(a.compute(cv::Point2f(751, 479), &d));
  EXPECT_FALSE(a.compute(cv::Point2f(-3, 10), &d));   // outside
  EXPECT_FALSE(a.compute(cv::Point2f(10, 500), &d));
}

// The descriptor by its definition, summed pixel by pixel: bit k is set when the box around the
// first point of pair k (turned by the angle, rounded) sums lower than the box around the second,
// with the image mirrored at its edges (reflect-101). computeAt must give it bit for bit, at the
// edges and under any rotation, for every box size.
TEST(OrbExtractor, DescriptorIsTheBoxComparisonsOfItsDefinition) {
  cv::Mat img(120, 160, CV_8UC1);
  cv::randu(img, 0, 256);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);  // some ties and near-ties, some structure
  auto mirrored = [&](int x, int y) {
    return static_cast<int>(img.at<std::uint8_t>(cv::borderInterpolate(y, img.rows, cv::BORDER_REFLECT_101),
                                                 cv::borderInterpolate(x, img.cols, cv::BORDER_REFLECT_101)));
  };
  int checked = 0;
  for (const int box : {1, 5, 9}) {
    OrbExtractor orb(box, false);
    orb.prepare(img);
    const int h = box / 2;
    auto boxSum = [&](int x, int y) {
      int sum = 0;
      for (int dy = -h; dy <= h; ++dy)
        for (int dx = -h; dx <= h; ++dx) sum += mirrored(x + dx, y + dy);
      return sum;
    };
    for (const cv::Point2f px : {cv::Point2f(0, 0), cv::Point2f(159, 119), cv::Point2f(3.4f, 60.6f),
                                 cv::Point2f(80, 2), cv::Point2f(77.5f, 61.2f)})
      for (const double angle : {0.0, 0.3, -1.2, 2.9}) {
        OrbDescriptor d;
        ASSERT_TRUE(orb.computeAt(px, angle, &d));
        const float c = static_cast<float>(std::cos(angle)), s = static_cast<float>(std::sin(angle));
        const int cx = cvRound(px.x), cy = cvRound(px.y);
        for (int k = 0; k < 256; ++k) {
          const auto& p = orb.pattern()[static_cast<std::size_t>(k)];
          const int x1 = cvRound(c * p[0] - s * p[1]), y1 = cvRound(s * p[0] + c * p[1]);
          const int x2 = cvRound(c * p[2] - s * p[3]), y2 = cvRound(s * p[2] + c * p[3]);
          const bool bit = boxSum(cx + x1, cy + y1) < boxSum(cx + x2, cy + y2);
          ASSERT_EQ(bit, ((d[static_cast<std::size_t>(k >> 6)] >> (k & 63)) & 1u) != 0)
              << "box " << box << " point " << px << " angle " << angle << " bit " << k;
          ++checked;
        }
      }
  }
  EXPECT_EQ(checked, 3 * 5 * 4 * 256);
}

namespace {

// The gate experiment on one descriptor orientation: measured statistics and the shares the default
// gate keeps / rejects. Computed once per orientation (the steered test compares with the upright).
struct GateExperiment {
  test::OrbPairSets pairs;
  test::DistanceStats st_warp, st_klt, st_true, st_rev, st_shift;
  double keep_true = 0.0, keep_warp = 0.0, keep_klt = 0.0, rej_rev = 0.0, rej_shift = 0.0;
};

GateExperiment measureGate(bool steer) {
  GateExperiment e;
  const test::OrbPairSets& s = e.pairs = test::collectOrbPairs(20, 12, 2024, steer);
  std::vector<int> all_true = s.warp_true;
  all_true.insert(all_true.end(), s.klt_true.begin(), s.klt_true.end());
  e.st_warp = test::distanceStats(s.warp_true);
  e.st_klt = test::distanceStats(s.klt_true);
  e.st_true = test::distanceStats(all_true);
  e.st_rev = test::distanceStats(s.reversed);
  e.st_shift = test::distanceStats(s.shifted);
  const OrbGateOptions o;  // defaults
  e.keep_true = keptShare(all_true, o);
  e.keep_warp = keptShare(s.warp_true, o);
  e.keep_klt = keptShare(s.klt_true, o);
  e.rej_rev = 1.0 - keptShare(s.reversed, o);
  e.rej_shift = 1.0 - keptShare(s.shifted, o);

  std::printf("---- orientation: %s\n", steer ? "intensity centroid (steered)" : "none (default)");
  printStats("matched: rotation warps", e.st_warp);
  printStats("matched: KLT real frames", e.st_klt);
  printStats("matched: all", e.st_true);
  printStats("unmatched: reversed order", e.st_rev);
  printStats("unmatched: 5-30 px shifts", e.st_shift);
  std::printf("[paper]    matched peak 18.5, unmatched peak 124.7, unmatched std 21.8\n");
  std::printf("[measured] gate (defaults): keeps %.1f%% of true pairs (warps %.1f%%, KLT %.1f%%), rejects %.1f%% "
              "of reversed and %.1f%% of shifted pairs\n",
              100 * e.keep_true, 100 * e.keep_warp, 100 * e.keep_klt, 100 * e.rej_rev, 100 * e.rej_shift);
  {
    OrbGateOptions m;
    m.matched_peak = e.st_true.mode;
    m.matched_sigma = e.st_true.stddev;
    m.unmatched_peak = e.st_rev.mode;
    m.unmatched_sigma = e.st_rev.stddev;
    std::printf("[measured] gate with the spreads measured here (%.1f +- %.1f, %.1f +- %.1f): keeps %.1f%% of true, "
                "rejects %.1f%% reversed, %.1f%% shifted\n",
                m.matched_peak, m.matched_sigma, m.unmatched_peak, m.unmatched_sigma, 100 * keptShare(all_true, m),
                100 * (1 - keptShare(s.reversed, m)), 100 * (1 - keptShare(s.shifted, m)));
  }
  // Rejection of the shifted pairs by shift length: the short shifts are the hard ones.
  for (double lo = 5.0; lo < 30.0; lo += 5.0) {
    std::vector<int> bin;
    for (std::size_t i = 0; i < s.shifted.size(); ++i)
      if (s.shift_px[i] >= lo && s.shift_px[i] < lo + 5.0) bin.push_back(s.shifted[i]);
    std::printf("[measured]   shift %2.0f-%2.0f px: rejected %.1f%% (mean distance %.1f)\n", lo, lo + 5.0,
                100.0 * (1.0 - keptShare(bin, o)), test::distanceStats(bin).mean);
  }
  return e;
}

const GateExperiment& gateExperiment(bool steer) {
  static const GateExperiment upright = measureGate(false);
  if (!steer) return upright;
  static const GateExperiment steered = measureGate(true);
  return steered;
}

}  // namespace

// Measured (upright, the default): keeps 99.5 % of true pairs, rejects 100 % reversed / 99.3 % shifted;
// matched peak 3, reversed mean 130.
TEST(OrbGate, KeepsTruePairsAndRejectsWrongOnes) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const GateExperiment& e = gateExperiment(false);
  ASSERT_GT(e.pairs.warp_true.size(), 1000u);
  ASSERT_GT(e.pairs.klt_true.size(), 1000u);
  ASSERT_GT(e.pairs.reversed.size(), 1000u);
  ASSERT_GT(e.pairs.shifted.size(), 1000u);
  EXPECT_GE(e.keep_true, 0.98);
  EXPECT_GE(e.keep_warp, 0.97);
  EXPECT_GE(e.keep_klt, 0.98);
  EXPECT_GE(e.rej_rev, 0.99);
  EXPECT_GE(e.rej_shift, 0.98);
  // The distributions are separated as in the paper's Figure 3.
  EXPECT_LT(e.st_true.mode, 15.0);
  EXPECT_LT(e.st_true.mean, 15.0);
  EXPECT_GT(e.st_rev.mean, 110.0);
  EXPECT_GT(e.st_shift.mean, 100.0);
}

// The paper's intensity-centroid orientation, kept as an option: without roll it costs true pairs
// (measured: keeps 94.5 % against 99.5 % upright; warps 90.6 %) and moves the unmatched peak down
// (reversed mean 103 against 130), while still rejecting the wrong pairs (100 % / 99.1 %).
TEST(OrbGate, SteeredDescriptorForComparison) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const GateExperiment& up = gateExperiment(false);
  const GateExperiment& e = gateExperiment(true);
  ASSERT_GT(e.pairs.warp_true.size(), 1000u);
  ASSERT_GT(e.pairs.klt_true.size(), 1000u);
  ASSERT_GT(e.pairs.reversed.size(), 1000u);
  EXPECT_GE(e.keep_true, 0.92);
  EXPECT_GE(e.keep_warp, 0.87);
  EXPECT_GE(e.rej_rev, 0.99);
  EXPECT_GE(e.rej_shift, 0.97);
  EXPECT_LT(e.keep_true, up.keep_true - 0.02);  // why upright (gyro-turned) is the default
  EXPECT_GT(e.st_true.stddev, up.st_true.stddev);
  EXPECT_LT(e.st_rev.mean, up.st_rev.mean - 10.0);
}

TEST(OrbGate, GyroSteeringKeepsPairsUnderRoll) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  // True pairs under a camera roll (about the optical axis, slightly tilted): the descriptor of the
  // warped frame upright (kNone), turned by its own centroid angle (kIntensityCentroid, both frames),
  // or turned by the gyro roll (kGyro).
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  const CameraModel cam = test::eurocCalibration().cameraModel();
  DetectorOptions dopt;
  dopt.max_features = 300;
  GridDetector det(dopt);
  std::vector<cv::Point2f> pts;
  det.detect(frames.images[0], {}, &pts);
  OrbExtractor up0(5, false), up1(5, false), st0(5, true), st1(5, true);
  up0.prepare(frames.images[0]);
  st0.prepare(frames.images[0]);
  const OrbGateOptions o;
  double kept_none_10 = 0, kept_gyro_10 = 0;
  for (double deg : {3.0, 10.0, 20.0}) {
    const Mat3 R = expSO3(Vec3(0.05, -0.03, 1.0).normalized() * deg * M_PI / 180.0);
    cv::Mat valid;
    const cv::Mat warped = test::warpByRotation(frames.images[0], cam, R, 1.0, 5, &valid);
    up1.prepare(warped);
    st1.prepare(warped);
    const double roll = logSO3(R).z();
    int n = 0, k_none = 0, k_cent = 0, k_gyro = 0;
    for (const auto& p : pts) {
      cv::Point2f q;
      if (!test::trueWarpedPosition(cam, R, p, &q) || !valid.at<unsigned char>(cvRound(q.y), cvRound(q.x))) continue;
      if (q.x < 20 || q.y < 20 || q.x > 731 || q.y > 459) continue;
      OrbDescriptor a, b, c, d, e;
      up0.compute(p, &a);
      up1.compute(q, &b);
      st0.compute(p, &c);
      st1.compute(q, &d);
      up1.computeAt(q, -roll, &e);
      ++n;
      k_none += classifyOrbDistance(hammingDistance(a, b), o) != GateDecision::kOutlier;
      k_cent += classifyOrbDistance(hammingDistance(c, d), o) != GateDecision::kOutlier;
      k_gyro += classifyOrbDistance(hammingDistance(a, e), o) != GateDecision::kOutlier;
    }
    ASSERT_GT(n, 100);
    std::printf("[measured] roll %4.1f deg: true pairs kept, upright %.1f%%, intensity centroid %.1f%%, gyro-steered "
                "%.1f%% (n=%d)\n", deg, 100.0 * k_none / n, 100.0 * k_cent / n, 100.0 * k_gyro / n, n);
    if (deg == 10.0) {
      kept_none_10 = static_cast<double>(k_none) / n;
      kept_gyro_10 = static_cast<double>(k_gyro) / n;
    }
    EXPECT_GE(static_cast<double>(k_gyro) / n, 0.9) << deg;
  }
  EXPECT_GT(kept_gyro_10, kept_none_10);
}
