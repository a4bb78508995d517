#include "mono_msckf/core/frontend/gyro_bias_feedback.h"

namespace mono_msckf {
namespace {
constexpr std::size_t kMaxEstimates = 64;  // bounded if the front-end stops asking
constexpr double kTimeSlackS = 1e-6;       // the same frame time through double conversions
}  // namespace

void GyroBiasFeedback::addEstimate(double frame_t_s, const Vec3& bg_rad_s) {
  if (!bg_rad_s.allFinite() || !std::isfinite(frame_t_s)) return;
  if (!estimates_.empty() && frame_t_s <= estimates_.back().first) restart();  // timeline went back
  estimates_.emplace_back(frame_t_s, bg_rad_s);
  if (estimates_.size() > kMaxEstimates) estimates_.pop_front();
}

Vec3 GyroBiasFeedback::biasForFrame(double t_s) {
  if (!frames_.empty() && t_s <= frames_.back()) restart();  // timeline went back
  frames_.push_back(t_s);
  while (frames_.size() > static_cast<std::size_t>(lag_frames_) + 1) frames_.pop_front();
  if (frames_.size() <= static_cast<std::size_t>(lag_frames_)) return current_;
  const double newest_allowed = frames_.front() + kTimeSlackS;  // the frame lag_frames before t_s
  bool taken = false;
  while (!estimates_.empty() && estimates_.front().first <= newest_allowed) {
    current_ = estimates_.front().second;
    estimates_.pop_front();
    taken = true;
  }
  if (taken) ++used_;
  return current_;
}

void GyroBiasFeedback::restart() {
  frames_.clear();
  estimates_.clear();
  current_ = Vec3::Zero();
}

}  // namespace mono_msckf
