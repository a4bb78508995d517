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

ImuNoiseMeter::ImuNoiseMeter(const ImuNoiseMeterOptions& options) : options_(options) {
  scales_[0].tau_s = kShortTauS;
  scales_[1].tau_s = kFrameTauS;
  reset();
}

void ImuNoiseMeter::reset() {
  have_last_ = false;
  capacity_ = min_entries_ = 0;
  for (Scale& sc : scales_) {
    sc.window.clear();
    sc.next = 0;
    sc.dirty = true;
  }
  restartChain();
}

void ImuNoiseMeter::restartChain() {
  chain_dt_ = 0.0;
  since_recompute_ = 0;
  for (Scale& sc : scales_) {
    sc.samples = 0;
    sc.sum.setZero();
  }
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
  if (chain_dt_ == 0.0) {
    chain_dt_ = dt;
    // Each scale's samples per mean, and the windows' sizes, at this rate (kept while it holds).
    const std::size_t cap = std::max<std::size_t>(8, static_cast<std::size_t>(std::lround(options_.window_s / dt)));
    const std::size_t need = std::max<std::size_t>(8, static_cast<std::size_t>(std::lround(options_.min_window_s / dt)));
    for (Scale& sc : scales_) {
      const int m = std::clamp(static_cast<int>(std::lround(sc.tau_s / dt)), 1, 100);
      if (m != sc.m || cap != capacity_) {
        sc.window.clear();
        sc.next = 0;
        sc.dirty = true;
      }
      sc.m = m;
      sc.prefix.assign(3 * m + 1, Vec6::Zero());
    }
    capacity_ = std::max(cap, need);
    min_entries_ = need;
  } else if (dt > 1.5 * chain_dt_ || dt < chain_dt_ / 1.5) {
    restartChain();  // a gap or a new rate: means across it would not be comparable
    return;
  }
  Vec6 x;
  x << s.gyro_rad_s, s.accel_m_s2;
  for (Scale& sc : scales_) addToScale(x, &sc);
  if (++since_recompute_ >= kRecomputeEvery) {
    since_recompute_ = 0;
    for (Scale& sc : scales_) sc.dirty = true;
  }
}

void ImuNoiseMeter::addToScale(const Vec6& x, Scale* sc) {
  const std::size_t len = sc->prefix.size();  // 3m + 1
  sc->sum += x;
  sc->prefix[sc->samples % len] = sc->sum;
  ++sc->samples;
  if (sc->samples < len) return;
  // d = mean(k-m, k] - 2 mean(k-2m, k-m] + mean(k-3m, k-2m] = (S_k - 3 S_k-m + 3 S_k-2m - S_k-3m) / m
  const std::size_t k = sc->samples - 1;
  const std::size_t m = static_cast<std::size_t>(sc->m);
  const Vec6 d = (sc->prefix[k % len] - 3.0 * sc->prefix[(k - m) % len] + 3.0 * sc->prefix[(k - 2 * m) % len] -
                  sc->prefix[(k - 3 * m) % len]) /
                 static_cast<double>(m);
  const double tau = m * chain_dt_;
  const Vec6 v = d.cwiseAbs2() * (tau / 6.0);
  if (sc->window.size() < capacity_) {
    sc->window.push_back(v);
  } else {
    sc->window[sc->next] = v;
    sc->next = (sc->next + 1) % capacity_;
  }
}

bool ImuNoiseMeter::scaleReady(const Scale& sc) const { return !sc.window.empty() && sc.window.size() >= min_entries_; }

void ImuNoiseMeter::recompute(const Scale& sc) const {
  sc.dirty = false;
  const std::size_t n = sc.window.size();
  scratch_.resize(n);
  double sum[2] = {0.0, 0.0};
  for (int axis = 0; axis < 6; ++axis) {
    for (std::size_t k = 0; k < n; ++k) scratch_[k] = sc.window[k][axis];
    std::nth_element(scratch_.begin(), scratch_.begin() + n / 2, scratch_.end());
    sum[axis / 3] += scratch_[n / 2] / kMedianOfChi2Dof1;
  }
  sc.gyro2 = sum[0] / 3.0;
  sc.accel2 = sum[1] / 3.0;
}

bool ImuNoiseMeter::measuredAt(double tau_s, double* gyro_density, double* accel_density) const {
  const Scale& sc = tau_s < 0.5 * (kShortTauS + kFrameTauS) ? scales_[0] : scales_[1];
  if (!scaleReady(sc)) return false;
  if (sc.dirty) recompute(sc);
  *gyro_density = std::sqrt(sc.gyro2);
  *accel_density = std::sqrt(sc.accel2);
  return true;
}

bool ImuNoiseMeter::measured(double* gyro_density, double* accel_density) const {
  double g0, a0, g1, a1;
  if (!measuredAt(kShortTauS, &g0, &a0) || !measuredAt(kFrameTauS, &g1, &a1)) return false;
  *gyro_density = std::min(g0, g1);
  *accel_density = std::min(a0, a1);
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
