// The IMU stream checks the nodelets share: drops, jump back, gaps, counters.
#include <cmath>

#include <gtest/gtest.h>

#include "mono_msckf/ros/imu_stream_check.h"

using namespace mono_msckf;

namespace {
ImuSample at(double t) {
  ImuSample s;
  s.t_s = t;
  s.accel_m_s2 = Vec3(0, 0, 9.81);
  return s;
}
}  // namespace

TEST(ImuStreamCheck, DropsBadSamplesAndReportsGaps) {
  ImuStreamCheck c;
  c.setRate(200.0);
  c.setJumpBack(0.5);
  EXPECT_EQ(c.check(at(10.0)).action, ImuStreamCheck::Action::kUse);
  EXPECT_TRUE(c.check(at(10.005)).message.empty());
  ImuSample nan = at(10.010);
  nan.gyro_rad_s.y() = std::nan("");
  const auto r_nan = c.check(nan);
  EXPECT_EQ(r_nan.action, ImuStreamCheck::Action::kDrop);
  EXPECT_NE(r_nan.message.find("NaN"), std::string::npos);
  EXPECT_EQ(c.check(at(10.005)).action, ImuStreamCheck::Action::kDrop);  // duplicate
  EXPECT_EQ(c.check(at(10.001)).action, ImuStreamCheck::Action::kDrop);  // small step back
  EXPECT_EQ(c.dropped(), 3u);
  // 10.005 -> 10.030: 4 samples missing at 200 Hz, logged, sample used.
  const auto r_gap = c.check(at(10.030));
  EXPECT_EQ(r_gap.action, ImuStreamCheck::Action::kUse);
  EXPECT_NE(r_gap.message.find("4 samples missing"), std::string::npos) << r_gap.message;
  EXPECT_EQ(c.missing(), 4u);
}

TEST(ImuStreamCheck, JumpBackAsksForAResetThenAcceptsTheNewTimeline) {
  ImuStreamCheck c;
  c.setJumpBack(0.5);
  EXPECT_EQ(c.check(at(100.0)).action, ImuStreamCheck::Action::kUse);
  const auto r = c.check(at(20.0));  // bag looped
  EXPECT_EQ(r.action, ImuStreamCheck::Action::kJumpBack);
  EXPECT_NE(r.message.find("jumped back"), std::string::npos);
  c.reset();
  EXPECT_EQ(c.check(at(20.0)).action, ImuStreamCheck::Action::kUse);
  EXPECT_EQ(c.check(at(20.005)).action, ImuStreamCheck::Action::kUse);
  EXPECT_EQ(c.dropped(), 0u);
}
