#include "mono_msckf/core/frontend/detector.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace mono_msckf {

std::string DetectorOptions::validate() const {
  if (grid_rows < 1 || grid_cols < 1) return "detector.grid_rows/grid_cols: must be >= 1";
  if (max_features < 1) return "detector.max_features: must be >= 1";
  if (min_features_per_cell < 0 || min_features_per_cell > maxPerCell())
    return "detector.min_features_per_cell: must be in [0, ceil(max_features / cells)]";
  if (!(min_distance_px >= 1.0)) return "detector.min_distance_px: must be >= 1";
  if (!(quality_level > 0.0 && quality_level < 1.0)) return "detector.quality_level: must be in (0, 1)";
  if (block_size_px < 3 || block_size_px % 2 == 0) return "detector.block_size_px: must be odd and >= 3";
  if (border_px < 0) return "detector.border_px: must be >= 0";
  return std::string();
}

void DetectorOptions::print(std::ostream& os) const {
  os << "detector: grid " << grid_rows << "x" << grid_cols << ", max_features " << max_features
     << " (<= " << maxPerCell() << "/cell), refill below " << min_features_per_cell << "/cell, min_distance "
     << min_distance_px << " px, quality " << quality_level << ", block " << block_size_px << " px, border "
     << border_px << " px\n";
}

int GridDetector::cellOf(const cv::Point2f& px, const cv::Size& size) const {
  if (!(px.x >= 0.0f && px.y >= 0.0f && px.x < size.width && px.y < size.height)) return -1;
  const int c = std::min(options_.grid_cols - 1, static_cast<int>(px.x * options_.grid_cols / size.width));
  const int r = std::min(options_.grid_rows - 1, static_cast<int>(px.y * options_.grid_rows / size.height));
  return r * options_.grid_cols + c;
}

std::vector<int> GridDetector::countPerCell(const std::vector<cv::Point2f>& live, const cv::Size& size) const {
  std::vector<int> count(static_cast<std::size_t>(options_.grid_rows * options_.grid_cols), 0);
  for (const auto& p : live) {
    const int c = cellOf(p, size);
    if (c >= 0) ++count[static_cast<std::size_t>(c)];
  }
  return count;
}

bool GridDetector::needsDetection(const std::vector<cv::Point2f>& live, const cv::Size& size) const {
  for (int n : countPerCell(live, size))
    if (n < options_.min_features_per_cell) return true;
  return false;
}

void GridDetector::detect(const cv::Mat& gray, const std::vector<cv::Point2f>& live,
                          std::vector<cv::Point2f>* added) {
  CV_Assert(gray.type() == CV_8UC1);
  const cv::Size size = gray.size();
  const std::vector<int> count = countPerCell(live, size);
  const int radius = static_cast<int>(std::ceil(options_.min_distance_px));

  // Mask: no corner in the border or within min_distance of a live track.
  mask_.create(size, CV_8UC1);
  mask_.setTo(0);
  const int b = options_.border_px;
  if (size.width <= 2 * b || size.height <= 2 * b) return;
  mask_(cv::Rect(b, b, size.width - 2 * b, size.height - 2 * b)).setTo(255);
  for (const auto& p : live) cv::circle(mask_, cv::Point(cvRound(p.x), cvRound(p.y)), radius, cv::Scalar(0), -1);

  const int max_per_cell = options_.maxPerCell();
  std::vector<cv::Point2f> corners;
  for (int r = 0; r < options_.grid_rows; ++r) {
    for (int c = 0; c < options_.grid_cols; ++c) {
      const int have = count[static_cast<std::size_t>(r * options_.grid_cols + c)];
      if (have >= options_.min_features_per_cell) continue;
      const int want = max_per_cell - have;
      if (want <= 0) continue;
      const int x0 = c * size.width / options_.grid_cols, x1 = (c + 1) * size.width / options_.grid_cols;
      const int y0 = r * size.height / options_.grid_rows, y1 = (r + 1) * size.height / options_.grid_rows;
      const cv::Rect cell(x0, y0, x1 - x0, y1 - y0);
      // The quality threshold is relative to the cell's own best corner, so a dim cell still gets
      // its share (a global threshold would leave weakly textured regions empty).
      cv::goodFeaturesToTrack(gray(cell), corners, want, options_.quality_level, options_.min_distance_px,
                              mask_(cell), options_.block_size_px, false);
      for (auto& p : corners) {
        p.x += static_cast<float>(x0);
        p.y += static_cast<float>(y0);
        added->push_back(p);
        // Keeps corners of the next cells away from this one across the cell border.
        cv::circle(mask_, cv::Point(cvRound(p.x), cvRound(p.y)), radius, cv::Scalar(0), -1);
      }
    }
  }
}

}  // namespace mono_msckf
