#include "mono_msckf/core/imu/imu_noise_meter.h"

#include <algorithm>
#include <cmath>

namespace mono_msckf {
namespace {
// Median of chi-square with one degree of freedom: the median of d^2 is this x var d.
constexpr double kMedianOfChi2Dof1 = 0.454936;
// New differences between two recomputations of the medians (0.25 s at 200 Hz).
constexpr std::size_t kRecomputeEvery = 25;
}  // namespace

const OptionList<ImuNoiseMeterOptions>& imuNoiseMeterOptionList() {
  using O = ImuNoiseMeterOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("adaptive", &O::adaptive, checks::any<bool>(), "",
          "raise the IMU noise densities to what the samples show when that is clearly more than imu/ says "
          "(vibration); false: the configured densities throughout")
        .add("window_s", &O::window_s, checks::interval(0.5, false, 600.0, false), "s",
             "the IMU's noise is measured over this much of its newest data")
        .add("min_window_s", &O::min_window_s, checks::positive<double>(), "s",
             "measured this long before the densities may be raised")
        .add("max_factor", &O::max_factor, checks::atLeast(1.0), "",
             "the densities are never raised beyond this x the configured ones");
    l.rule("min_window_s <= window_s", [](const O& o) {
      return o.min_window_s <= o.window_s ? std::string() : "min_window_s must be <= window_s";
    });
    return l;
  }();
  return list;
}

std::string ImuNoiseMeterOptions::validate() const { return imuNoiseMeterOptionList().errorText(*this); }

ImuNoiseMeter::ImuNoiseMeter(const ImuNoiseMeterOptions& options) : options_(options) { reset(); }

void ImuNoiseMeter::reset() {
  ring_.clear();
  next_ = 0;
  capacity_ = 0;
  min_entries_ = 0;
  since_recompute_ = 0;
  dirty_ = true;
  gyro2_ = accel2_ = 0.0;
  have_last_ = false;
  restartChain();
}

void ImuNoiseMeter::restartChain() {
  chain_dt_ = 0.0;
  per_average_ = 0;
  in_group_ = 0;
  averages_ = 0;
  sum_gyro_.setZero();
  sum_accel_.setZero();
}

void ImuNoiseMeter::add(const ImuSample& s) {
  if (!s.allFinite()) return;
  if (!have_last_) {
    have_last_ = true;
    last_t_ = s.t_s;
    return;  // a step is needed to know the rate
  }
  const double dt = s.t_s - last_t_;
  last_t_ = s.t_s;
  if (!(dt > 0.0)) {
    restartChain();
    return;
  }
  if (per_average_ == 0) {
    chain_dt_ = dt;
    per_average_ = std::clamp(static_cast<int>(std::lround(kMeterTauS / dt)), 1, 50);
    // The window holds window_s of differences at this rate; min_window_s of them are needed.
    const double per_entry_s = per_average_ * dt;
    min_entries_ = std::max<std::size_t>(8, static_cast<std::size_t>(std::lround(options_.min_window_s / per_entry_s)));
    const std::size_t cap =
        std::max(min_entries_, static_cast<std::size_t>(std::lround(options_.window_s / per_entry_s)));
    if (cap != capacity_) {
      capacity_ = cap;
      ring_.clear();
      next_ = 0;
      dirty_ = true;
    }
  } else if (dt > 1.5 * chain_dt_ || dt < chain_dt_ / 1.5) {
    restartChain();  // a gap or a new rate: averages across it would not be comparable
    return;
  }
  if (in_group_ == 0) group_t0_ = s.t_s - dt;
  sum_gyro_ += s.gyro_rad_s;
  sum_accel_ += s.accel_m_s2;
  if (++in_group_ < per_average_) return;
  const double tau = s.t_s - group_t0_;
  addAverage(sum_gyro_ / per_average_, sum_accel_ / per_average_, tau);
  in_group_ = 0;
  sum_gyro_.setZero();
  sum_accel_.setZero();
}

void ImuNoiseMeter::addAverage(const Vec3& gyro, const Vec3& accel, double tau) {
  if (averages_ >= 2) {
    const Vec3 dg = gyro - 2.0 * gyro_prev_[1] + gyro_prev_[0];
    const Vec3 da = accel - 2.0 * accel_prev_[1] + accel_prev_[0];
    Entry e;
    for (int i = 0; i < 3; ++i) {
      e.v[i] = dg[i] * dg[i] * tau / 6.0;
      e.v[3 + i] = da[i] * da[i] * tau / 6.0;
    }
    if (ring_.size() < capacity_) {
      ring_.push_back(e);
    } else {
      ring_[next_] = e;
      next_ = (next_ + 1) % capacity_;
    }
    if (++since_recompute_ >= kRecomputeEvery) {
      since_recompute_ = 0;
      dirty_ = true;
    }
  }
  gyro_prev_[0] = gyro_prev_[1];
  accel_prev_[0] = accel_prev_[1];
  gyro_prev_[1] = gyro;
  accel_prev_[1] = accel;
  ++averages_;
}

void ImuNoiseMeter::recompute() const {
  dirty_ = false;
  gyro2_ = accel2_ = 0.0;
  if (ring_.empty()) return;
  const std::size_t n = ring_.size();
  scratch_.resize(n);
  double sum[2] = {0.0, 0.0};
  for (int axis = 0; axis < 6; ++axis) {
    for (std::size_t k = 0; k < n; ++k) scratch_[k] = ring_[k].v[axis];
    std::nth_element(scratch_.begin(), scratch_.begin() + n / 2, scratch_.end());
    sum[axis / 3] += scratch_[n / 2] / kMedianOfChi2Dof1;
  }
  gyro2_ = sum[0] / 3.0;
  accel2_ = sum[1] / 3.0;
}

bool ImuNoiseMeter::measured(double* gyro_density, double* accel_density) const {
  if (ring_.empty() || ring_.size() < min_entries_) return false;
  if (dirty_) recompute();
  *gyro_density = std::sqrt(gyro2_);
  *accel_density = std::sqrt(accel2_);
  return true;
}

ImuNoise ImuNoiseMeter::inUse(const ImuNoise& configured) const {
  ImuNoise n = configured;
  double g = 0.0, a = 0.0;
  if (!options_.adaptive || !measured(&g, &a)) return n;
  auto raise = [this](double conf, double meas) {
    if (!(meas > kRaiseAboveConfigured * conf)) return conf;
    return std::min(meas, options_.max_factor * conf);
  };
  n.gyro_noise_density = raise(configured.gyro_noise_density, g);
  n.accel_noise_density = raise(configured.accel_noise_density, a);
  return n;
}

}  // namespace mono_msckf
