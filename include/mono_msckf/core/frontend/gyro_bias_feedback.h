// The back-end's gyro bias handed back to the front-end (whose KLT seeds and gyro-steered ORB
// pattern integrate the raw gyro), with a fixed lag in frames: the frame at t uses the estimate of
// the frame lag_frames before it. The nodelets run the front-end of frame k while the back-end still
// works on frame k-1, the offline runner runs them in series; with the same lag both hand the same
// bias to the same frame, so a live run and an offline run of one bag stay the same run. The default
// lag (10 frames, 0.5 s at 20 Hz) leaves the back-end that much slack (100 ms of wall time with a bag
// played at 5x; a lag of 2 was exceeded on a loaded machine); the bias changes over minutes.
// Times are the frames' IMU-clock times as the front-end sees them (stamp + configured timeshift).
#pragma once

#include <deque>
#include <utility>

#include "mono_msckf/core/math/quaternion.h"

namespace mono_msckf {

class GyroBiasFeedback {
 public:
  explicit GyroBiasFeedback(int lag_frames = 10) : lag_frames_(lag_frames) {}

  // An estimate of the back-end after the frame at frame_t_s (frames in time order; a non-finite
  // bias is ignored).
  void addEstimate(double frame_t_s, const Vec3& bg_rad_s);
  // Once per front-end frame, in time order: the bias to use for the frame at t_s (zero until an
  // estimate of a frame lag_frames earlier exists).
  Vec3 biasForFrame(double t_s);
  // A new timeline (bag looped, played again): the frame history, the estimates and the bias in use
  // are forgotten, as in a process started on that data (a live replay stays the offline run).
  // Both calls detect a timeline that went back by themselves.
  void restart();
  std::size_t estimatesUsed() const { return used_; }
  int lagFrames() const { return lag_frames_; }

 private:
  int lag_frames_;
  std::deque<double> frames_;                      // the front-end's last lag_frames + 1 frame times
  std::deque<std::pair<double, Vec3>> estimates_;  // back-end estimates not yet superseded
  Vec3 current_ = Vec3::Zero();
  std::size_t used_ = 0;                           // estimates taken into use
};

}  // namespace mono_msckf
