#include "mono_msckf/core/init/static_init.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mono_msckf {

const char* toString(StillStatus s) {
  switch (s) {
    case StillStatus::kStill: return "still";
    case StillStatus::kMoving: return "moving";
    case StillStatus::kTooFewFeatures: return "too few tracked features to judge motion";
    case StillStatus::kBadFrame: return "bad frame";
  }
  return "unknown";
}

void StaticInitializer::reset() {
  counter_ = 0;
  start_t_ = 0.0;
  last_t_ = -1e300;
  start_px_.clear();
}

void StaticInitializer::restart(const FeatureFrame& f) {
  counter_ = 1;
  start_t_ = f.t_s;
  start_px_.clear();
  for (const auto& o : f.features) start_px_[o.id] = o.px;
}

StillStatus StaticInitializer::addFrame(const FeatureFrame& f) {
  if (!std::isfinite(f.t_s) || !(f.t_s > last_t_)) return StillStatus::kBadFrame;
  last_t_ = f.t_s;
  if (static_cast<int>(f.features.size()) < opt_.still_min_tracked_features) {
    counter_ = 0;
    start_px_.clear();
    return StillStatus::kTooFewFeatures;
  }
  if (counter_ == 0) {
    restart(f);
    return StillStatus::kStill;
  }
  if (f.num_tracked < opt_.still_min_tracked_features || f.max_displacement_px < 0.0) {
    restart(f);
    return StillStatus::kTooFewFeatures;
  }
  // Frame-to-frame motion (front-end figure) and, as in Algorithm 1, motion since the first still
  // frame (a slow drift stays below the per-frame threshold but not below this one).
  double total = 0.0;
  int common = 0;
  for (const auto& o : f.features) {
    auto it = start_px_.find(o.id);
    if (it == start_px_.end()) continue;
    total = std::max(total, static_cast<double>((o.px - it->second).norm()));
    ++common;
  }
  const bool moved = f.max_displacement_px > opt_.still_max_displacement_px ||
                     total > 2.0 * opt_.still_max_displacement_px ||
                     common < opt_.still_min_tracked_features;
  if (moved) {
    restart(f);
    return common < opt_.still_min_tracked_features ? StillStatus::kTooFewFeatures : StillStatus::kMoving;
  }
  ++counter_;
  return StillStatus::kStill;
}

bool StaticInitializer::initialize(const ImuBuffer& imu, double t_end_s, StaticInitResult* out,
                                   std::string* why) const {
  std::vector<ImuSample> s;
  double t_begin = std::max(start_t_, t_end_s - opt_.still_max_window_s);
  // After a reset the first still frames can precede the first IMU sample (a negative camera time
  // shift, IMU arriving late): use the part the IMU covers once it spans still_min_frames frames,
  // instead of waiting for the scene to move and the still interval to start again.
  if (!imu.empty() && imu.front().t_s > t_begin && imu.front().t_s < t_end_s && counter_ > 1) {
    const double frame_period = (t_end_s - start_t_) / (counter_ - 1);
    if (t_end_s - imu.front().t_s >= (opt_.still_min_frames - 1) * frame_period) t_begin = imu.front().t_s;
  }
  if (!imu.between(t_begin, t_end_s, &s)) {
    if (why) *why = "IMU does not cover the still interval";
    return false;
  }
  // between() returns interpolated end points plus every stored sample inside; a gap shows as a
  // long step between consecutive entries.
  for (std::size_t k = 1; k < s.size(); ++k) {
    if (s[k].t_s - s[k - 1].t_s > opt_.still_max_imu_gap_s) {
      if (why) *why = "IMU gap in the still interval (still_max_imu_gap_s)";
      return false;
    }
  }
  // Mean and std over the stored samples inside (the interpolated ends would double-count).
  const std::size_t first = s.size() > 2 ? 1 : 0, last = s.size() > 2 ? s.size() - 1 : s.size();
  const double n = static_cast<double>(last - first);
  Vec3 mg = Vec3::Zero(), ma = Vec3::Zero(), sg = Vec3::Zero(), sa = Vec3::Zero();
  for (std::size_t k = first; k < last; ++k) {
    mg += s[k].gyro_rad_s;
    ma += s[k].accel_m_s2;
  }
  mg /= n;
  ma /= n;
  for (std::size_t k = first; k < last; ++k) {
    sg += (s[k].gyro_rad_s - mg).cwiseAbs2();
    sa += (s[k].accel_m_s2 - ma).cwiseAbs2();
  }
  sg = (sg / n).cwiseSqrt();
  sa = (sa / n).cwiseSqrt();
  if (sa.maxCoeff() > opt_.still_max_accel_std_m_s2 || sg.maxCoeff() > opt_.still_max_gyro_std_rad_s) {
    if (why) *why = "IMU not still over the interval (accel/gyro std beyond still_max_*_std)";
    return false;
  }
  const double g = opt_.propagator.gravity_in_w.norm();
  if (std::fabs(ma.norm() - g) > 0.1 * g) {
    if (why) *why = "mean accelerometer norm far from gravity: not still";
    return false;
  }
  // Specific force of a still body is -g = +z|g| in the world: align it with +z, yaw free.
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(ma, -opt_.propagator.gravity_in_w);
  out->state = ImuState();
  out->state.t_s = t_end_s;
  out->state.q_w_b = Quaternion::fromEigen(q.normalized());
  out->state.bg_rad_s = mg;
  out->P.setZero();
  const double rp = opt_.init_roll_pitch_std_rad * opt_.init_roll_pitch_std_rad;
  out->P.diagonal() << rp, rp, opt_.init_yaw_std_rad * opt_.init_yaw_std_rad,
      Vec3::Constant(opt_.init_vel_std_m_s * opt_.init_vel_std_m_s),
      Vec3::Constant(opt_.init_pos_std_m * opt_.init_pos_std_m),
      Vec3::Constant(opt_.init_bg_std_rad_s * opt_.init_bg_std_rad_s),
      Vec3::Constant(opt_.init_ba_std_m_s2 * opt_.init_ba_std_m_s2);
  out->still_start_s = t_begin;
  out->imu_samples = static_cast<int>(n);
  out->accel_std_m_s2 = sa;
  out->gyro_std_rad_s = sg;
  return true;
}

}  // namespace mono_msckf
