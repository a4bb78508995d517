// Shi-Tomasi (minimum-eigenvalue) corner detection on a grid: new corners only in the cells that are
// short of live tracks, never closer than min_distance_px to a live track or to each other, so the
// features stay spread over the image (a well-spread set constrains rotation and translation better
// than a clump on one textured object).
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/core/config/option_list.h"

namespace mono_msckf {

struct DetectorOptions {
  int grid_rows = 4;
  int grid_cols = 5;
  int max_features = 150;           // whole image (live + new); a cell holds at most ceil(max_features / cells)
  int min_features_per_cell = 4;    // a cell with fewer live tracks than this is refilled
  double min_distance_px = 20.0;    // between any two features (new-new and new-live)
  // Corner response >= quality_level * best response of the cell. Per-cell relative, so a small
  // value: at 0.01 one strong corner (a lamp) empties its cell (measured: 91% of the EuRoC cells
  // filled at 0.01, 100% at 0.001); flat windows are refused later by KLT's min-eigenvalue test.
  double quality_level = 0.001;
  int block_size_px = 3;            // structure-tensor window
  int border_px = 8;                // no detection closer than this to the image edge
  // 0: corner response at full resolution; 1: on the half-resolution image (4x fewer pixels, the
  // corner positions are then on the even pixel grid; KLT tracks them just as well). See bench.
  int pyramid_level = 1;

  int maxPerCell() const {
    const int cells = grid_rows * grid_cols;
    return cells > 0 ? (max_features + cells - 1) / cells : 0;
  }
  // Every bad value, one per line (optionList()); empty when valid.
  std::string validate() const;
  void print(std::ostream& os) const;
};
// Keys under frontend/detector/ (config/option_list.h).
const OptionList<DetectorOptions>& detectorOptionList();

class GridDetector {
 public:
  explicit GridDetector(const DetectorOptions& options) : options_(options) {}

  // Cell index of a pixel (row-major), -1 outside the image.
  int cellOf(const cv::Point2f& px, const cv::Size& size) const;
  // Live tracks per cell.
  std::vector<int> countPerCell(const std::vector<cv::Point2f>& live, const cv::Size& size) const;
  // True when some cell has fewer than min_features_per_cell live tracks.
  bool needsDetection(const std::vector<cv::Point2f>& live, const cv::Size& size) const;

  // Appends new corners to *added (8-bit gray image), strongest first within each cell, emptiest
  // cells first while the max_features budget lasts. half_res (optional, pyramid_level 1): the
  // half-resolution image if the caller has one already (e.g. level 1 of the KLT pyramid).
  void detect(const cv::Mat& gray, const std::vector<cv::Point2f>& live, std::vector<cv::Point2f>* added,
              const cv::Mat* half_res = nullptr);

  const DetectorOptions& options() const { return options_; }

 private:
  DetectorOptions options_;
  cv::Mat mask_;  // reused between frames: 255 where a new corner may go (full resolution)
  cv::Mat half_;  // half-resolution image
  cv::Mat eig_;   // corner response of one cell
  struct Candidate {
    float response;
    int x, y;  // full-resolution pixel
  };
  std::vector<Candidate> candidates_;
};

}  // namespace mono_msckf
