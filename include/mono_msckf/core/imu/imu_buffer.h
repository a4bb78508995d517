// Time-ordered, bounded buffer of IMU samples: the single gate every IMU reading passes.
// Rejects non-finite samples and timestamps that do not increase (duplicates, a bag looping back),
// reports why, and interpolates a sample at an arbitrary time (an image timestamp) so clones are
// taken at the exact image time, not at the nearest IMU sample.
#pragma once

#include <cstddef>
#include <deque>
#include <vector>

#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

enum class ImuPushResult { kAccepted, kNonFinite, kNotIncreasing, kImplausible };
const char* toString(ImuPushResult r);

class ImuBuffer {
 public:
  // capacity: samples kept at most (oldest dropped first); max_abs_gyro / max_abs_accel: readings
  // beyond these are sensor faults (ADIS16448 range: 1000 deg/s, 18 g).
  explicit ImuBuffer(std::size_t capacity = 4000, double max_abs_gyro_rad_s = 35.0,
                     double max_abs_accel_m_s2 = 200.0);

  ImuPushResult push(const ImuSample& s);

  bool empty() const { return samples_.empty(); }
  std::size_t size() const { return samples_.size(); }
  std::size_t capacity() const { return capacity_; }
  const ImuSample& front() const { return samples_.front(); }
  const ImuSample& back() const { return samples_.back(); }
  const std::deque<ImuSample>& samples() const { return samples_; }
  // Number of samples dropped because the buffer was full (should stay 0 in normal use).
  std::size_t overflowCount() const { return overflow_; }

  // Linear interpolation at t; false when t is outside [front.t, back.t].
  bool interpolate(double t, ImuSample* out) const;
  // Samples covering [t0, t1]: an interpolated sample at t0, every stored sample strictly
  // inside, and an interpolated sample at t1. False if [t0, t1] is not covered.
  bool between(double t0, double t1, std::vector<ImuSample>* out) const;
  // Drops samples older than t, keeping the last one at or before t (needed to interpolate at t).
  void dropBefore(double t);
  void clear() { samples_.clear(); }

 private:
  std::deque<ImuSample> samples_;
  std::size_t capacity_;
  double max_abs_gyro_;
  double max_abs_accel_;
  std::size_t overflow_ = 0;
};

}  // namespace mono_msckf
