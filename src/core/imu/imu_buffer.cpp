#include "mono_msckf/core/imu/imu_buffer.h"

#include <algorithm>

namespace mono_msckf {

const char* toString(ImuPushResult r) {
  switch (r) {
    case ImuPushResult::kAccepted: return "accepted";
    case ImuPushResult::kNonFinite: return "non-finite IMU sample dropped";
    case ImuPushResult::kNotIncreasing: return "IMU timestamp not increasing (duplicate or backwards): sample dropped";
    case ImuPushResult::kImplausible: return "IMU reading beyond the sensor range: sample dropped";
  }
  return "unknown";
}

ImuBuffer::ImuBuffer(std::size_t capacity, double max_abs_gyro_rad_s, double max_abs_accel_m_s2)
    : capacity_(std::max<std::size_t>(capacity, 2)),
      max_abs_gyro_(max_abs_gyro_rad_s),
      max_abs_accel_(max_abs_accel_m_s2) {}

ImuPushResult ImuBuffer::push(const ImuSample& s) {
  if (!s.allFinite()) return ImuPushResult::kNonFinite;
  if (s.gyro_rad_s.cwiseAbs().maxCoeff() > max_abs_gyro_ || s.accel_m_s2.cwiseAbs().maxCoeff() > max_abs_accel_)
    return ImuPushResult::kImplausible;
  if (!samples_.empty() && !(s.t_s > samples_.back().t_s)) return ImuPushResult::kNotIncreasing;
  if (samples_.size() >= capacity_) {
    samples_.pop_front();
    ++overflow_;
  }
  samples_.push_back(s);
  return ImuPushResult::kAccepted;
}

namespace {
ImuSample lerp(const ImuSample& a, const ImuSample& b, double t) {
  const double span = b.t_s - a.t_s;
  const double w = span > 0.0 ? (t - a.t_s) / span : 0.0;
  ImuSample s;
  s.t_s = t;
  s.gyro_rad_s = (1.0 - w) * a.gyro_rad_s + w * b.gyro_rad_s;
  s.accel_m_s2 = (1.0 - w) * a.accel_m_s2 + w * b.accel_m_s2;
  return s;
}
}  // namespace

bool ImuBuffer::interpolate(double t, ImuSample* out) const {
  if (samples_.empty() || t < samples_.front().t_s || t > samples_.back().t_s) return false;
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t,
                             [](const ImuSample& s, double tt) { return s.t_s < tt; });
  if (it->t_s == t) {
    *out = *it;
    return true;
  }
  *out = lerp(*(it - 1), *it, t);
  return true;
}

bool ImuBuffer::between(double t0, double t1, std::vector<ImuSample>* out) const {
  out->clear();
  if (!(t1 > t0)) return false;
  ImuSample first, last;
  if (!interpolate(t0, &first) || !interpolate(t1, &last)) return false;
  out->push_back(first);
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t0,
                             [](double tt, const ImuSample& s) { return tt < s.t_s; });
  for (; it != samples_.end() && it->t_s < t1; ++it) out->push_back(*it);
  out->push_back(last);
  return true;
}

void ImuBuffer::dropBefore(double t) {
  while (samples_.size() >= 2 && samples_[1].t_s <= t) samples_.pop_front();
}

}  // namespace mono_msckf
