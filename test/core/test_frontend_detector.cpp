// Grid Shi-Tomasi detection on real EuRoC frames: spread over the grid, per-cell caps, spacing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "mono_msckf/core/frontend/detector.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

TEST(GridDetector, SpreadsOverTheGridOnRealFrames) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames();
  ASSERT_GE(frames.images.size(), 90u);
  for (int max_features : {150, 300}) {
    DetectorOptions opt;
    opt.max_features = max_features;
    ASSERT_EQ(opt.validate(), "");
    GridDetector det(opt);
    int cells_total = 0, cells_filled = 0, features_total = 0, frames_used = 0;
    double min_dist = 1e9;
    for (std::size_t f = 0; f < frames.images.size(); f += 15) {
      std::vector<cv::Point2f> added;
      det.detect(frames.images[f], {}, &added);
      const std::vector<int> count = det.countPerCell(added, frames.images[f].size());
      for (int c : count) {
        EXPECT_LE(c, opt.maxPerCell());  // no cell above its max
        ++cells_total;
        cells_filled += c >= opt.min_features_per_cell;
      }
      for (std::size_t i = 0; i < added.size(); ++i)
        for (std::size_t j = i + 1; j < added.size(); ++j)
          min_dist = std::min(min_dist, static_cast<double>(std::hypot(added[i].x - added[j].x, added[i].y - added[j].y)));
      features_total += static_cast<int>(added.size());
      ++frames_used;
    }
    const double share = static_cast<double>(cells_filled) / cells_total;
    std::printf("[measured] max_features %d: %.1f features/frame, %.1f%% of cells with >= %d features, closest pair "
                "%.1f px (min_distance %.0f)\n",
                max_features, static_cast<double>(features_total) / frames_used, 100.0 * share,
                opt.min_features_per_cell, min_dist, opt.min_distance_px);
    EXPECT_GE(share, 0.9);
    EXPECT_GE(min_dist, opt.min_distance_px - 1.0);
    EXPECT_GE(features_total, frames_used * max_features * 8 / 10);
  }
}

TEST(GridDetector, OnlyRefillsShortCellsAwayFromLiveTracks) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  ASSERT_EQ(frames.images.size(), 1u);
  DetectorOptions opt;
  GridDetector det(opt);
  std::vector<cv::Point2f> first;
  det.detect(frames.images[0], {}, &first);
  const cv::Size size = frames.images[0].size();
  EXPECT_FALSE(det.needsDetection(first, size));
  // Keep only the tracks of the left half: the right-half cells must be refilled, the left ones left alone.
  std::vector<cv::Point2f> live;
  for (const auto& p : first)
    if (p.x < size.width * 0.4f) live.push_back(p);
  ASSERT_TRUE(det.needsDetection(live, size));
  std::vector<cv::Point2f> added;
  det.detect(frames.images[0], live, &added);
  ASSERT_FALSE(added.empty());
  const std::vector<int> before = det.countPerCell(live, size);
  std::vector<cv::Point2f> all = live;
  all.insert(all.end(), added.begin(), added.end());
  const std::vector<int> after = det.countPerCell(all, size);
  double closest_to_live = 1e9;
  for (const auto& a : added)
    for (const auto& l : live) closest_to_live = std::min(closest_to_live, static_cast<double>(std::hypot(a.x - l.x, a.y - l.y)));
  for (std::size_t c = 0; c < after.size(); ++c) {
    EXPECT_LE(after[c], opt.maxPerCell());
    if (before[c] >= opt.min_features_per_cell) {
      EXPECT_EQ(after[c], before[c]) << "cell " << c;
    }
  }
  std::printf("[measured] refill: %zu live, %zu added, closest new-to-live %.1f px\n", live.size(), added.size(),
              closest_to_live);
  EXPECT_GE(closest_to_live, opt.min_distance_px - 1.0);
  EXPECT_FALSE(det.needsDetection(all, size));
}

TEST(GridDetector, BlackImageGivesNoCorners) {
  DetectorOptions opt;
  GridDetector det(opt);
  std::vector<cv::Point2f> added;
  det.detect(cv::Mat(480, 752, CV_8UC1, cv::Scalar(0)), {}, &added);
  EXPECT_TRUE(added.empty());
}
