// Offline input: a recorded sequence, either a rosbag (EuRoC topics by default) or an EuRoC ASL
// folder, read without roscore. All IMU samples are loaded up front (small); images are decoded one
// at a time, in timestamp order.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

// Nanosecond stamp -> seconds exactly as ros::Time::toSec() computes it (sec + nsec * 1e-9), so the
// offline runner and the nodelets see bit-identical times for the same bag.
double nsToSec(std::int64_t t_ns);

class SequenceReader {
 public:
  virtual ~SequenceReader() = default;
  // Every IMU sample, in file order (the caller checks order and finiteness).
  virtual const std::vector<ImuSample>& imu() const = 0;
  virtual std::size_t numImages() const = 0;
  // Next image as 8-bit gray, in stamp order; false at the end.
  // An image that cannot be decoded returns true with an empty image and *warning. An input that
  // cannot be read on (a corrupt bag record) returns false early, with error() saying where.
  virtual bool next(double* t_s, cv::Mat* gray, std::string* warning) = 0;
  virtual std::string describe() const = 0;
  // Why reading stopped before the end of the input (empty when it was read to the end): file and
  // position. The IMU and images before that point are still delivered.
  virtual std::string error() const { return ""; }
};

// Opens a bag file or an ASL folder (a directory containing mav0/). False with *error on failure.
std::unique_ptr<SequenceReader> openSequence(const std::string& path, const std::string& image_topic,
                                             const std::string& imu_topic, std::string* error);

}  // namespace mono_msckf
