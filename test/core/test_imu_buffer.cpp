// IMU buffer: ordering, bad-sample rejection, bounded size, interpolation at image times.
#include <gtest/gtest.h>

#include "mono_msckf/core/imu/imu_buffer.h"

using namespace mono_msckf;

namespace {
ImuSample sample(double t, double g = 0.0, double a = 9.81) {
  ImuSample s;
  s.t_s = t;
  s.gyro_rad_s = Vec3(g, 2 * g, -g);
  s.accel_m_s2 = Vec3(0, 0, a);
  return s;
}
}  // namespace

TEST(ImuBuffer, RejectsNonFiniteDuplicateBackwardsAndImplausible) {
  ImuBuffer buf(100);
  EXPECT_EQ(buf.push(sample(1.0)), ImuPushResult::kAccepted);
  EXPECT_EQ(buf.push(sample(1.0)), ImuPushResult::kNotIncreasing);
  EXPECT_EQ(buf.push(sample(0.5)), ImuPushResult::kNotIncreasing);
  ImuSample nan = sample(1.1);
  nan.accel_m_s2.y() = std::nan("");
  EXPECT_EQ(buf.push(nan), ImuPushResult::kNonFinite);
  ImuSample nan_t = sample(std::nan(""));
  EXPECT_EQ(buf.push(nan_t), ImuPushResult::kNonFinite);
  EXPECT_EQ(buf.push(sample(1.2, 1e3)), ImuPushResult::kImplausible);
  EXPECT_EQ(buf.push(sample(1.3)), ImuPushResult::kAccepted);
  EXPECT_EQ(buf.size(), 2u);  // only the good samples, none lost
}

TEST(ImuBuffer, StaysBoundedDroppingOldest) {
  ImuBuffer buf(50);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(buf.push(sample(i * 0.005)), ImuPushResult::kAccepted);
  EXPECT_EQ(buf.size(), 50u);
  EXPECT_EQ(buf.overflowCount(), 950u);
  EXPECT_NEAR(buf.front().t_s, 950 * 0.005, 1e-12);
}

TEST(ImuBuffer, InterpolatesLinearlyAndCoversIntervals) {
  ImuBuffer buf(100);
  for (int i = 0; i <= 10; ++i) buf.push(sample(i * 0.01, i * 0.1));
  ImuSample s;
  ASSERT_TRUE(buf.interpolate(0.025, &s));
  EXPECT_NEAR(s.gyro_rad_s.x(), 0.25, 1e-12);
  EXPECT_NEAR(s.t_s, 0.025, 1e-15);
  EXPECT_FALSE(buf.interpolate(0.2, &s));
  EXPECT_FALSE(buf.interpolate(-0.001, &s));

  std::vector<ImuSample> seg;
  ASSERT_TRUE(buf.between(0.015, 0.047, &seg));
  ASSERT_EQ(seg.size(), 5u);  // 0.015, 0.02, 0.03, 0.04, 0.047
  EXPECT_NEAR(seg.front().t_s, 0.015, 1e-15);
  EXPECT_NEAR(seg.back().t_s, 0.047, 1e-15);
  EXPECT_NEAR(seg.back().gyro_rad_s.x(), 0.47, 1e-12);
  for (size_t i = 1; i < seg.size(); ++i) EXPECT_GT(seg[i].t_s, seg[i - 1].t_s);
  EXPECT_FALSE(buf.between(0.05, 0.2, &seg));  // not covered yet: caller waits for IMU

  buf.dropBefore(0.045);
  EXPECT_NEAR(buf.front().t_s, 0.04, 1e-12);  // keeps the sample needed to interpolate at 0.045
  ASSERT_TRUE(buf.interpolate(0.045, &s));
}
