#include "mono_msckf/core/frontend/detector.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace mono_msckf {

const OptionList<DetectorOptions>& detectorOptionList() {
  using O = DetectorOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("grid_rows", &O::grid_rows, checks::atLeast(1), "count", "grid cells vertically")
        .add("grid_cols", &O::grid_cols, checks::atLeast(1), "count", "grid cells horizontally")
        .add("max_features", &O::max_features, checks::atLeast(1), "count",
             "features in the whole image at most (a cell holds at most ceil(max_features / cells))")
        .add("min_features_per_cell", &O::min_features_per_cell, checks::atLeast(0), "count",
             "a cell with fewer live tracks is refilled")
        .add("min_distance_px", &O::min_distance_px, checks::atLeast(1.0), "px",
             "minimum distance between two features (new-new and new-live)")
        .add("quality_level", &O::quality_level, checks::interval(0.0, true, 1.0, true), "ratio",
             "corner response >= this x best response of the cell; per-cell relative, so small: at 0.01 "
             "one strong corner empties its cell (91% of EuRoC cells filled at 0.01, 100% at 0.001)")
        .add("block_size_px", &O::block_size_px,
             OptionCheck<int>{"odd and >= 3", [](const int& v) { return v >= 3 && v % 2 == 1; }}, "px",
             "structure-tensor window")
        .add("border_px", &O::border_px, checks::atLeast(0), "px", "no detection closer than this to the image edge")
        .add("pyramid_level", &O::pyramid_level, checks::within(0, 1), "",
             "0: corner response at full resolution; 1: on the half-resolution image (4x fewer pixels)")
        .rule("min_features_per_cell <= ceil(max_features / (grid_rows x grid_cols))", [](const O& o) {
          return o.min_features_per_cell <= o.maxPerCell() ? std::string()
                                                           : "min_features_per_cell must be <= ceil(max_features / "
                                                             "(grid_rows x grid_cols)) = " +
                                                                 std::to_string(o.maxPerCell());
        });
    return l;
  }();
  return list;
}

std::string DetectorOptions::validate() const { return detectorOptionList().errorText(*this); }

void DetectorOptions::print(std::ostream& os) const {
  os << "detector:\n";
  detectorOptionList().print(os, *this);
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
                          std::vector<cv::Point2f>* added, const cv::Mat* half_res) {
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
  const int scale = options_.pyramid_level == 1 ? 2 : 1;
  const cv::Mat* level = &gray;
  if (scale == 2) {
    if (half_res && half_res->type() == CV_8UC1 && half_res->cols == (size.width + 1) / 2 &&
        half_res->rows == (size.height + 1) / 2) {
      level = half_res;
    } else {
      cv::pyrDown(gray, half_);
      level = &half_;
    }
  }
  // Emptiest cells first, so that the budget (max_features) goes where tracks are missing.
  std::vector<int> order;
  for (int i = 0; i < options_.grid_rows * options_.grid_cols; ++i)
    if (count[static_cast<std::size_t>(i)] < options_.min_features_per_cell) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return count[a] < count[b]; });
  int budget = options_.max_features - static_cast<int>(live.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    {
      const int cell = order[k];
      const int r = cell / options_.grid_cols, c = cell % options_.grid_cols;
      const int have = count[static_cast<std::size_t>(cell)];
      // A fair share of what is left, so that the last cells are not starved by the first ones;
      // what a poorly textured cell does not use goes to the next ones.
      const int cells_left = static_cast<int>(order.size() - k);
      const int share = (budget + cells_left - 1) / cells_left;
      const int want = std::min(max_per_cell - have, share);
      if (want <= 0) continue;
      const int x0 = c * size.width / options_.grid_cols, x1 = (c + 1) * size.width / options_.grid_cols;
      const int y0 = r * size.height / options_.grid_rows, y1 = (r + 1) * size.height / options_.grid_rows;
      // The cell at the detection level; the filters read the pixels around the ROI from the parent.
      const int lx0 = x0 / scale, ly0 = y0 / scale;
      const int lx1 = std::min(level->cols, (x1 + scale - 1) / scale), ly1 = std::min(level->rows, (y1 + scale - 1) / scale);
      if (lx1 - lx0 < 3 || ly1 - ly0 < 3) continue;
      cv::cornerMinEigenVal((*level)(cv::Rect(lx0, ly0, lx1 - lx0, ly1 - ly0)), eig_, options_.block_size_px, 3);
      double max_response = 0.0;
      cv::minMaxLoc(eig_, nullptr, &max_response);
      if (!(max_response > 0.0)) continue;
      // The quality threshold is relative to the cell's own best corner, so a dim cell still gets its
      // share (a global threshold would leave weakly textured regions empty).
      const float thr = static_cast<float>(options_.quality_level * max_response);
      candidates_.clear();
      for (int y = 1; y + 1 < eig_.rows; ++y) {
        const float* up = eig_.ptr<float>(y - 1);
        const float* row = eig_.ptr<float>(y);
        const float* dn = eig_.ptr<float>(y + 1);
        for (int x = 1; x + 1 < eig_.cols; ++x) {
          const float v = row[x];
          if (v < thr) continue;
          // 3x3 local maximum (ties broken towards the first)
          if (v < row[x - 1] || v <= row[x + 1] || v < up[x - 1] || v < up[x] || v < up[x + 1] || v <= dn[x - 1] ||
              v <= dn[x] || v <= dn[x + 1])
            continue;
          const int fx = (lx0 + x) * scale, fy = (ly0 + y) * scale;
          if (fx >= size.width || fy >= size.height || !mask_.at<unsigned char>(fy, fx)) continue;
          candidates_.push_back({v, fx, fy});
        }
      }
      std::sort(candidates_.begin(), candidates_.end(),
                [](const Candidate& a, const Candidate& b) { return a.response > b.response; });
      int taken = 0;
      for (const Candidate& cand : candidates_) {
        if (taken >= want) break;
        // The mask holds live tracks and the corners accepted so far (also of neighbouring cells).
        if (!mask_.at<unsigned char>(cand.y, cand.x)) continue;
        added->emplace_back(static_cast<float>(cand.x), static_cast<float>(cand.y));
        cv::circle(mask_, cv::Point(cand.x, cand.y), radius, cv::Scalar(0), -1);
        ++taken;
        --budget;
      }
    }
  }
}

}  // namespace mono_msckf
