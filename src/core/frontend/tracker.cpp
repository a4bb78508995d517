#include "mono_msckf/core/frontend/tracker.h"

#include <algorithm>
#include <cmath>

#include <opencv2/video/tracking.hpp>

#include "mono_msckf/core/frontend/lucas_kanade.h"

namespace mono_msckf {

const OptionList<KltOptions>& kltOptionList() {
  using O = KltOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("window_px", &O::window_px,
          OptionCheck<int>{"odd and >= 5", [](const int& v) { return v >= 5 && v % 2 == 1; }}, "px",
          "square search window at every level")
        .add("pyramid_levels", &O::pyramid_levels, checks::within(1, 8), "count",
             "levels including full resolution (OpenCV maxLevel = levels - 1)")
        .add("max_iterations", &O::max_iterations, checks::atLeast(1), "count", "per level")
        .add("epsilon_px", &O::epsilon_px, checks::positive<double>(), "px",
             "stop when an iteration moves less than this")
        .add("min_eig_threshold", &O::min_eig_threshold, checks::positive<double>(), "",
             "rejects textureless windows (OpenCV minEigThreshold)")
        .add("forward_backward", &O::forward_backward, checks::any<bool>(), "", "track back and compare")
        .add("fb_threshold_px", &O::fb_threshold_px, checks::any<double>(), "px",
             "max forward-backward error (> 0 when forward_backward is on)")
        .add("fb_basin_px", &O::fb_basin_px, checks::atLeast(0.0), "px",
             "backward pass through the fewest pyramid levels 0..L whose reach fb_basin_px * 2^L covers the "
             "point's forward move from its seed; 0: always all levels")
        .add("forward_basin_px", &O::forward_basin_px, checks::atLeast(0.0), "px",
             "forward pass at full resolution first; a point failing there or landing further than this from "
             "its seed is tracked again through the whole pyramid; 0: always the whole pyramid")
        .add("border_px", &O::border_px, checks::atLeast(0), "px", "tracked points closer than this to the edge are dropped")
        .add("opencv_lk", &O::opencv_lk, checks::any<bool>(), "",
             "track with cv::calcOpticalFlowPyrLK instead of the AVX2 kernel (CPUs without AVX2 always do)")
        .rule("fb_threshold_px > 0 when forward_backward is on", [](const O& o) {
          return !o.forward_backward || (std::isfinite(o.fb_threshold_px) && o.fb_threshold_px > 0.0)
                     ? std::string()
                     : "fb_threshold_px must be > 0 when forward_backward is on";
        });
    return l;
  }();
  return list;
}

std::string KltOptions::validate() const { return kltOptionList().errorText(*this); }

void KltOptions::print(std::ostream& os) const {
  os << "klt:\n";
  kltOptionList().print(os, *this);
}

void KltTracker::lucasKanade(const std::vector<cv::Mat>& from_pyramid, const std::vector<cv::Mat>& to_pyramid,
                             const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>* to,
                             std::vector<unsigned char>* status, int max_level) const {
  if (!options_.opencv_lk) {
    LucasKanadeParams p;
    p.window_px = options_.window_px;
    p.max_level = max_level;
    p.max_iterations = options_.max_iterations;
    p.epsilon_px = options_.epsilon_px;
    p.min_eig = options_.min_eig_threshold;
    if (trackLucasKanade(from_pyramid, to_pyramid, from, p, to, status)) return;
  }
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.max_iterations,
                              options_.epsilon_px);
  cv::calcOpticalFlowPyrLK(from_pyramid, to_pyramid, from, *to, *status, err_,
                           cv::Size(options_.window_px, options_.window_px), max_level, crit,
                           cv::OPTFLOW_USE_INITIAL_FLOW, options_.min_eig_threshold);
}

const cv::Mat* KltTracker::pyramidLevel(const std::vector<cv::Mat>& pyramid, int level) {
  const std::size_t stride = pyramid.size() >= 2 && pyramid[1].type() == CV_16SC2 ? 2 : 1;
  const std::size_t i = stride * static_cast<std::size_t>(level);
  return level >= 0 && i < pyramid.size() ? &pyramid[i] : nullptr;
}

void KltTracker::buildPyramid(const cv::Mat& gray, std::vector<cv::Mat>* pyramid) const {
  // Derivative images only for OpenCV's tracker: ours takes the gradients from the patch.
  const bool with_derivatives = options_.opencv_lk || !lucasKanadeAvailable();
  cv::buildOpticalFlowPyramid(gray, *pyramid, cv::Size(options_.window_px, options_.window_px),
                              options_.pyramid_levels - 1, with_derivatives);
}

void KltTracker::track(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& cur_pyramid,
                       const cv::Size& image_size, const std::vector<cv::Point2f>& prev_px,
                       const std::vector<cv::Point2f>* predicted_px, std::vector<cv::Point2f>* cur_px,
                       std::vector<unsigned char>* ok, const std::vector<unsigned char>* fine_first) const {
  const std::size_t n = prev_px.size();
  stats_ = KltStats();
  stats_.points = static_cast<int>(n);
  ok->assign(n, 0);
  cur_px->clear();
  if (n == 0) return;
  const int max_level = options_.pyramid_levels - 1;
  *cur_px = (predicted_px && predicted_px->size() == n) ? *predicted_px : prev_px;
  trackForward(prev_pyramid, cur_pyramid, prev_px, fine_first && fine_first->size() == n ? fine_first : nullptr,
               cur_px);

  const float b = static_cast<float>(options_.border_px);
  const float xmax = static_cast<float>(image_size.width - 1) - b;
  const float ymax = static_cast<float>(image_size.height - 1) - b;
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Point2f& p = (*cur_px)[i];
    (*ok)[i] = status_[i] && std::isfinite(p.x) && std::isfinite(p.y) && p.x >= b && p.y >= b && p.x <= xmax &&
               p.y <= ymax;
  }
  if (!options_.forward_backward) return;

  // Backward pass for the survivors. It must not start at the answer it is meant to check (the
  // previous position): a wrong forward match would then converge straight back and pass. It starts
  // at the forward result moved back by the seed's motion, prev + (fwd - seed), i.e. at the forward
  // result itself when unseeded, and at the inverse of the gyro prediction when seeded.
  const std::vector<cv::Point2f>& seed = (predicted_px && predicted_px->size() == n) ? *predicted_px : prev_px;
  std::vector<cv::Point2f> fwd;
  std::vector<std::size_t> idx;
  fwd.reserve(n);
  idx.reserve(n);
  back_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!(*ok)[i]) continue;
    fwd.push_back((*cur_px)[i]);
    back_.push_back(prev_px[i] + ((*cur_px)[i] - seed[i]));
    idx.push_back(i);
  }
  if (fwd.empty()) return;
  const double thr2 = options_.fb_threshold_px * options_.fb_threshold_px;
  auto check = [&](const std::vector<cv::Point2f>& back, const std::vector<unsigned char>& status,
                   const std::vector<std::size_t>& which) {
    for (std::size_t k = 0; k < which.size(); ++k) {
      const std::size_t i = which[k];
      const double dx = back[k].x - prev_px[i].x, dy = back[k].y - prev_px[i].y;
      if (!status[k] || !(dx * dx + dy * dy <= thr2)) (*ok)[i] = 0;
    }
  };
  if (!(options_.fb_basin_px > 0.0) || max_level == 0) {
    lucasKanade(cur_pyramid, prev_pyramid, fwd, &back_, &status_back_, max_level);
    check(back_, status_back_, idx);
    return;
  }
  // One call per number of levels: the points that the forward pass moved least need fewest.
  std::vector<int>& levels = back_levels_;
  levels.resize(idx.size());
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const cv::Point2f moved = fwd[k] - seed[idx[k]];
    const double d = std::hypot(moved.x, moved.y);
    int level = 0;
    while (level < max_level && d > options_.fb_basin_px * static_cast<double>(1 << level)) ++level;
    levels[k] = level;
    if (level == 0) ++stats_.backward_full_resolution;
  }
  for (int level = 0; level <= max_level; ++level) {
    group_fwd_.clear();
    group_back_.clear();
    group_idx_.clear();
    for (std::size_t k = 0; k < idx.size(); ++k) {
      if (levels[k] != level) continue;
      group_fwd_.push_back(fwd[k]);
      group_back_.push_back(back_[k]);
      group_idx_.push_back(idx[k]);
    }
    if (group_idx_.empty()) continue;
    lucasKanade(cur_pyramid, prev_pyramid, group_fwd_, &group_back_, &status_back_, level);
    check(group_back_, status_back_, group_idx_);
  }
}

void predictWithRotation(const CameraModel& camera, const Mat3& R_cprev_ccur, const std::vector<cv::Point2f>& prev_px,
                         std::vector<cv::Point2f>* predicted_px) {
  const Mat3 R_ccur_cprev = R_cprev_ccur.transpose();
  predicted_px->resize(prev_px.size());
  const double w = camera.width(), h = camera.height();
  // Beyond the field of view the radtan polynomial folds back: a point far outside would "project"
  // into the image. Predictions are trusted only up to 1.2x the widest normalized radius of the image.
  double r2_max = 0.0;
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w - 1, 0), Eigen::Vector2d(0, h - 1),
                                        Eigen::Vector2d(w - 1, h - 1)}) {
    Eigen::Vector2d uv;
    if (camera.undistort(corner, &uv)) r2_max = std::max(r2_max, uv.squaredNorm());
  }
  r2_max *= 1.44;
  for (std::size_t i = 0; i < prev_px.size(); ++i) {
    (*predicted_px)[i] = prev_px[i];
    Vec3 ray;
    if (!camera.backProject(Eigen::Vector2d(prev_px[i].x, prev_px[i].y), &ray)) continue;
    const Vec3 r_cur = R_ccur_cprev * ray;
    if (!(r_cur.z() > 1e-6)) continue;
    if ((r_cur.head<2>() / r_cur.z()).squaredNorm() > r2_max) continue;
    Eigen::Vector2d px;
    if (!camera.project(r_cur, &px)) continue;
    // Far outside the image the distortion polynomial is meaningless; keep the old position.
    if (px.x() < -0.5 * w || px.y() < -0.5 * h || px.x() > 1.5 * w || px.y() > 1.5 * h) continue;
    (*predicted_px)[i] = cv::Point2f(static_cast<float>(px.x()), static_cast<float>(px.y()));
  }
}

void KltTracker::trackForward(const std::vector<cv::Mat>& prev_pyramid, const std::vector<cv::Mat>& cur_pyramid,
                              const std::vector<cv::Point2f>& prev_px, const std::vector<unsigned char>* fine_first,
                              std::vector<cv::Point2f>* cur_px) const {
  const std::size_t n = prev_px.size();
  const int max_level = options_.pyramid_levels - 1;
  auto lk = [&](const std::vector<cv::Point2f>& from, std::vector<cv::Point2f>* to, std::vector<unsigned char>* status,
                int levels_above_full) { lucasKanade(prev_pyramid, cur_pyramid, from, to, status, levels_above_full); };
  const bool fine = options_.forward_basin_px > 0.0 && max_level > 0 && fine_first;
  if (!fine) {  // every point through the whole pyramid, in place
    lk(prev_px, cur_px, &status_, max_level);
    stats_.forward_full_pyramid = static_cast<int>(n);
    return;
  }
  status_.assign(n, 0);
  retry_prev_.clear();
  retry_cur_.clear();
  retry_idx_.clear();
  fine_prev_.clear();
  fine_cur_.clear();
  fine_idx_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const bool f = (*fine_first)[i] != 0;
    (f ? fine_prev_ : retry_prev_).push_back(prev_px[i]);
    (f ? fine_cur_ : retry_cur_).push_back((*cur_px)[i]);
    (f ? fine_idx_ : retry_idx_).push_back(i);
  }
  if (!fine_idx_.empty()) {
    seed_ = fine_cur_;
    lk(fine_prev_, &fine_cur_, &status_retry_, 0);
    // A point that moved further than the basin may have crossed into another minimum on the way:
    // only the coarse levels can tell.
    for (std::size_t k = 0; k < fine_idx_.size(); ++k) {
      const cv::Point2f moved = fine_cur_[k] - seed_[k];
      if (status_retry_[k] && std::hypot(moved.x, moved.y) <= options_.forward_basin_px) {
        (*cur_px)[fine_idx_[k]] = fine_cur_[k];
        status_[fine_idx_[k]] = 1;
      } else {
        retry_prev_.push_back(fine_prev_[k]);
        retry_cur_.push_back(seed_[k]);
        retry_idx_.push_back(fine_idx_[k]);
      }
    }
  }
  stats_.forward_full_pyramid = static_cast<int>(retry_idx_.size());
  if (retry_idx_.empty()) return;
  lk(retry_prev_, &retry_cur_, &status_retry_, max_level);
  for (std::size_t k = 0; k < retry_idx_.size(); ++k) {
    (*cur_px)[retry_idx_[k]] = retry_cur_[k];
    status_[retry_idx_[k]] = status_retry_[k];
  }
}

}  // namespace mono_msckf
