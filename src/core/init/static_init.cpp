#include "mono_msckf/core/init/static_init.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace mono_msckf {

const OptionList<StaticInitOptions>& staticInitOptionList() {
  using O = StaticInitOptions;
  using checks::atLeast;
  using checks::positive;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("still_max_displacement_px", &O::max_displacement_px, positive<double>(), "px",
          "max feature motion between frames to call the scene still")
        .add("still_displacement_quantile", &O::displacement_quantile, checks::interval(0.0, true, 1.0, false), "",
             "quantile of the track displacements judged, not the max (a few tracks jump under gain jitter)")
        .add("still_min_frames", &O::min_frames, atLeast(2), "frames",
             "consecutive still frames before initializing (0.85 s at 20 Hz)")
        .add("still_min_tracked_features", &O::min_tracked_features, atLeast(1), "count",
             "fewer tracked features: cannot judge motion")
        .add("still_max_imu_gap_s", &O::max_imu_gap_s, positive<double>(), "s",
             "a longer IMU gap in the still interval: wait")
        .add("still_max_window_s", &O::max_window_s, positive<double>(), "s",
             "IMU averaged over at most the last this much of the still interval")
        .add("still_max_accel_std_m_s2", &O::max_accel_std_m_s2, positive<double>(), "m/s^2",
             "accel std beyond this: not still (rotor vibration ~0.5)")
        .add("still_max_gyro_std_rad_s", &O::max_gyro_std_rad_s, positive<double>(), "rad/s",
             "gyro std beyond this: not still")
        .add("init_roll_pitch_std_rad", &O::roll_pitch_std_rad, positive<double>(), "rad",
             "initial std of roll and pitch")
        .add("init_yaw_std_rad", &O::yaw_std_rad, positive<double>(), "rad",
             "initial std of yaw (unobservable, arbitrary: near zero)")
        .add("init_pos_std_m", &O::pos_std_m, positive<double>(), "m", "initial std of position")
        .add("init_vel_std_m_s", &O::vel_std_m_s, positive<double>(), "m/s", "initial std of velocity")
        .add("init_bg_std_rad_s", &O::bg_std_rad_s, positive<double>(), "rad/s", "initial std of the gyro bias")
        .add("init_ba_std_m_s2", &O::ba_std_m_s2, positive<double>(), "m/s^2", "initial std of the accelerometer bias");
    return l;
  }();
  return list;
}

const char* toString(StillStatus s) {
  switch (s) {
    case StillStatus::kStill: return "still";
    case StillStatus::kMoving: return "moving";
    case StillStatus::kTooFewFeatures: return "too few tracked features to judge motion";
    case StillStatus::kBadFrame: return "bad frame";
  }
  return "unknown";
}

namespace {

// The q-quantile of v (reordered); -1 when empty.
double quantile(std::vector<double>* v, double q) {
  if (v->empty()) return -1.0;
  const std::size_t k = std::min(v->size() - 1, static_cast<std::size_t>(q * static_cast<double>(v->size())));
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return (*v)[k];
}

struct ImuSpread {
  Vec3 mean_gyro = Vec3::Zero(), mean_accel = Vec3::Zero(), std_gyro = Vec3::Zero(), std_accel = Vec3::Zero();
  int n = 0;
};

// Mean and std over s[first, last).
ImuSpread spreadOf(const std::vector<ImuSample>& s, std::size_t first, std::size_t last) {
  ImuSpread r;
  r.n = static_cast<int>(last - first);
  if (r.n <= 0) return r;
  for (std::size_t k = first; k < last; ++k) {
    r.mean_gyro += s[k].gyro_rad_s;
    r.mean_accel += s[k].accel_m_s2;
  }
  r.mean_gyro /= r.n;
  r.mean_accel /= r.n;
  for (std::size_t k = first; k < last; ++k) {
    r.std_gyro += (s[k].gyro_rad_s - r.mean_gyro).cwiseAbs2();
    r.std_accel += (s[k].accel_m_s2 - r.mean_accel).cwiseAbs2();
  }
  r.std_gyro = (r.std_gyro / r.n).cwiseSqrt();
  r.std_accel = (r.std_accel / r.n).cwiseSqrt();
  return r;
}

}  // namespace

void StaticInitializer::reset() {
  counter_ = 0;
  held_ = 0;
  start_t_ = 0.0;
  last_t_ = -1e300;
  last_step_px_ = -1.0;
  start_px_.clear();
  prev_px_.clear();
}

void StaticInitializer::restart(const FeatureFrame& f) {
  counter_ = 1;
  held_ = 0;
  start_t_ = f.t_s;
  start_px_.clear();
  for (const auto& o : f.features) start_px_[o.id] = o.px;
}

void StaticInitializer::displacements(const FeatureFrame& f, double* step_px, double* total_px, int* common) {
  std::vector<double> step, total;
  step.reserve(f.features.size());
  total.reserve(f.features.size());
  std::unordered_map<std::uint64_t, Eigen::Vector2f> start, prev;
  for (const auto& o : f.features) {
    prev[o.id] = o.px;
    const auto p = prev_px_.find(o.id);
    if (p != prev_px_.end()) step.push_back((o.px - p->second).norm());
    const auto s0 = start_px_.find(o.id);
    if (s0 != start_px_.end()) {
      total.push_back((o.px - s0->second).norm());
      start[o.id] = s0->second;
    } else {
      start[o.id] = o.px;  // born inside the interval: measured from here on
    }
  }
  *common = static_cast<int>(step.size());
  *step_px = quantile(&step, opt_.displacement_quantile);
  *total_px = quantile(&total, opt_.displacement_quantile);
  start_px_.swap(start);  // only live tracks are kept: bounded by the features per frame
  prev_px_.swap(prev);
}

StillStatus StaticInitializer::addFrame(const FeatureFrame& f) {
  if (!std::isfinite(f.t_s) || !(f.t_s > last_t_)) return StillStatus::kBadFrame;
  last_t_ = f.t_s;
  double step = -1.0, total = -1.0;
  int common = 0;
  displacements(f, &step, &total, &common);
  last_step_px_ = step;
  if (static_cast<int>(f.features.size()) < opt_.min_tracked_features) {
    counter_ = 0;
    start_px_.clear();
    return StillStatus::kTooFewFeatures;
  }
  if (counter_ == 0) {
    restart(f);
    return StillStatus::kStill;
  }
  if (common < opt_.min_tracked_features) {
    // Most tracks replaced at once (an exposure step): this frame cannot be judged; hold the
    // interval without counting it, for at most kMaxHeldFrames in a row.
    if (++held_ > kMaxHeldFrames) restart(f);
    return StillStatus::kTooFewFeatures;
  }
  held_ = 0;
  // Frame-to-frame motion and, as in Algorithm 1, motion since the first still frame (a slow drift
  // stays below the per-frame threshold but not below this one).
  if (step > opt_.max_displacement_px || total > 2.0 * opt_.max_displacement_px) {
    restart(f);
    return StillStatus::kMoving;
  }
  ++counter_;
  return StillStatus::kStill;
}

bool StaticInitializer::initialize(const ImuBuffer& imu, double t_end_s, StaticInitResult* out,
                                   std::string* why) const {
  std::vector<ImuSample> s;
  double t_begin = std::max(start_t_, t_end_s - opt_.max_window_s);
  // After a reset the first still frames can precede the first IMU sample (a negative camera time
  // shift, IMU arriving late): use the part the IMU covers once it spans still_min_frames frames,
  // instead of waiting for the scene to move and the still interval to start again.
  if (!imu.empty() && imu.front().t_s > t_begin && imu.front().t_s < t_end_s && counter_ > 1) {
    const double frame_period = (t_end_s - start_t_) / (counter_ - 1);
    if (t_end_s - imu.front().t_s >= (opt_.min_frames - 1) * frame_period) t_begin = imu.front().t_s;
  }
  if (!imu.between(t_begin, t_end_s, &s)) {
    if (why) *why = "IMU does not cover the still interval";
    return false;
  }
  // between() returns interpolated end points plus every stored sample inside; a gap shows as a
  // long step between consecutive entries.
  for (std::size_t k = 1; k < s.size(); ++k) {
    if (s[k].t_s - s[k - 1].t_s > opt_.max_imu_gap_s) {
      if (why) *why = "IMU gap in the still interval (still_max_imu_gap_s)";
      return false;
    }
  }
  // Mean and std over the stored samples inside (the interpolated ends would double-count).
  const std::size_t first = s.size() > 2 ? 1 : 0, last = s.size() > 2 ? s.size() - 1 : s.size();
  const ImuSpread spread = spreadOf(s, first, last);
  const double n = spread.n;
  const Vec3 &mg = spread.mean_gyro, &ma = spread.mean_accel, &sg = spread.std_gyro, &sa = spread.std_accel;
  if (sa.maxCoeff() > opt_.max_accel_std_m_s2 || sg.maxCoeff() > opt_.max_gyro_std_rad_s) {
    if (why) *why = "IMU not still over the interval (accel/gyro std beyond still_max_*_std)";
    return false;
  }
  const double g = gravity_in_w_.norm();
  if (std::fabs(ma.norm() - g) > 0.1 * g) {
    if (why) *why = "mean accelerometer norm far from gravity: not still";
    return false;
  }
  // Specific force of a still body is -g = +z|g| in the world: align it with +z, yaw free.
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(ma, -gravity_in_w_);
  out->state = ImuState();
  out->state.t_s = t_end_s;
  out->state.q_w_b = Quaternion::fromEigen(q.normalized());
  out->state.bg_rad_s = mg;
  out->P.setZero();
  const double rp = opt_.roll_pitch_std_rad * opt_.roll_pitch_std_rad;
  out->P.diagonal() << rp, rp, opt_.yaw_std_rad * opt_.yaw_std_rad,
      Vec3::Constant(opt_.vel_std_m_s * opt_.vel_std_m_s),
      Vec3::Constant(opt_.pos_std_m * opt_.pos_std_m),
      Vec3::Constant(opt_.bg_std_rad_s * opt_.bg_std_rad_s),
      Vec3::Constant(opt_.ba_std_m_s2 * opt_.ba_std_m_s2);
  out->still_start_s = t_begin;
  out->imu_samples = static_cast<int>(n);
  out->accel_std_m_s2 = sa;
  out->gyro_std_rad_s = sg;
  return true;
}

}  // namespace mono_msckf
