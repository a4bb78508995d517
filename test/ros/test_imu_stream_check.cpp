// The stream checks shared by both nodelets and the offline runner: drops, lone wild stamps, a
// confirmed jump of the timeline, gaps, counters; and the bounded IMU inbox.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/ros/imu_inbox.h"
#include "mono_msckf/ros/imu_stream_check.h"

using namespace mono_msckf;
using Action = ImuStreamCheck::Action;

namespace {
ImuSample at(double t) {
  ImuSample s;
  s.t_s = t;
  s.accel_m_s2 = Vec3(0, 0, 9.81);
  return s;
}

// Pushes one sample, returns what it released.
std::vector<ImuStreamCheck::Result> push(ImuStreamCheck* c, double t) {
  std::vector<ImuStreamCheck::Result> out;
  c->push(at(t), &out);
  return out;
}

// A 200 Hz stream from t0, n samples, with the released samples that were used collected.
void stream(ImuStreamCheck* c, double t0, int n, std::vector<double>* used, int* restarts = nullptr) {
  for (int k = 0; k < n; ++k) {
    for (const auto& r : push(c, t0 + 0.005 * k)) {
      if (r.action == Action::kRestart && restarts) ++*restarts;
      if (r.action != Action::kDrop) used->push_back(r.sample.t_s);
    }
  }
}
}  // namespace

TEST(ImuStreamCheck, DropsBadSamplesAndReportsGaps) {
  ImuStreamCheck c;
  c.setRate(200.0);
  ASSERT_EQ(push(&c, 10.0).at(0).action, Action::kUse);
  EXPECT_TRUE(push(&c, 10.005).at(0).message.empty());
  ImuSample nan = at(10.010);
  nan.gyro_rad_s.y() = std::nan("");
  std::vector<ImuStreamCheck::Result> out;
  c.push(nan, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].action, Action::kDrop);
  EXPECT_NE(out[0].message.find("NaN"), std::string::npos);
  EXPECT_EQ(push(&c, 10.005).at(0).action, Action::kDrop);  // duplicate
  EXPECT_EQ(push(&c, 10.001).at(0).action, Action::kDrop);  // small step back
  EXPECT_EQ(c.dropped(), 3u);
  // 10.005 -> 10.030: 4 samples missing at 200 Hz, logged, sample used.
  const auto gap = push(&c, 10.030);
  ASSERT_EQ(gap.size(), 1u);
  EXPECT_EQ(gap[0].action, Action::kUse);
  EXPECT_NE(gap[0].message.find("4 samples missing"), std::string::npos) << gap[0].message;
  EXPECT_EQ(c.missing(), 4u);
}

// The fault that once cost 10,669 of 12,671 samples: one stamp 1000 s in the future.
TEST(ImuStreamCheck, LoneFarFutureStampIsDroppedAndTheStreamKept) {
  ImuStreamCheck c;
  std::vector<double> used;
  stream(&c, 100.0, 100, &used);
  EXPECT_TRUE(push(&c, 1100.0).empty());  // held: cannot tell yet
  stream(&c, 100.5, 500, &used);
  EXPECT_EQ(used.size(), 600u);  // every good sample
  EXPECT_EQ(c.dropped(), 1u);
  EXPECT_EQ(c.wild(), 1u);
  EXPECT_EQ(c.restarts(), 0u);
  for (std::size_t k = 1; k < used.size(); ++k) ASSERT_GT(used[k], used[k - 1]);
}

TEST(ImuStreamCheck, LoneFarPastStampIsDroppedWithoutAReset) {
  ImuStreamCheck c;
  std::vector<double> used;
  int restarts = 0;
  stream(&c, 100.0, 100, &used, &restarts);
  const auto held = push(&c, 98.0);  // 2 s in the past
  EXPECT_TRUE(held.empty());
  const auto next = push(&c, 100.5);
  ASSERT_EQ(next.size(), 2u);
  EXPECT_EQ(next[0].action, Action::kDrop);
  EXPECT_NE(next[0].message.find("lone stamp"), std::string::npos) << next[0].message;
  EXPECT_EQ(next[1].action, Action::kUse);
  stream(&c, 100.505, 100, &used, &restarts);
  EXPECT_EQ(restarts, 0);
  EXPECT_EQ(used.size(), 200u);
}

TEST(ImuStreamCheck, ConfirmedJumpBackRestartsAndLosesNoSample) {
  ImuStreamCheck c;
  c.setTimeOptions({0.5, 1.0, 3});
  std::vector<double> used;
  int restarts = 0;
  stream(&c, 100.0, 50, &used, &restarts);
  // The bag loops to 20 s: the first 3 samples are held, the 4th confirms the new timeline.
  EXPECT_TRUE(push(&c, 20.0).empty());
  EXPECT_TRUE(push(&c, 20.005).empty());
  EXPECT_TRUE(push(&c, 20.010).empty());
  const auto confirm = push(&c, 20.015);
  ASSERT_EQ(confirm.size(), 4u);
  EXPECT_EQ(confirm[0].action, Action::kRestart);
  EXPECT_NE(confirm[0].message.find("jumped back"), std::string::npos) << confirm[0].message;
  EXPECT_DOUBLE_EQ(confirm[0].sample.t_s, 20.0);
  for (int k = 1; k < 4; ++k) EXPECT_EQ(confirm[k].action, Action::kUse);
  EXPECT_EQ(c.dropped(), 0u);
  EXPECT_EQ(c.restarts(), 1u);
  EXPECT_EQ(push(&c, 20.020).at(0).action, Action::kUse);
}

TEST(ImuStreamCheck, ConfirmedOutageIsAJumpAhead) {
  ImuStreamCheck c;
  std::vector<double> used;
  int restarts = 0;
  stream(&c, 100.0, 50, &used, &restarts);
  stream(&c, 105.0, 50, &used, &restarts);  // 4.75 s without IMU, then the stream goes on
  EXPECT_EQ(restarts, 1);
  EXPECT_EQ(used.size(), 100u);
  EXPECT_EQ(c.dropped(), 0u);
}

TEST(ImuStreamCheck, GapBelowTheJumpThresholdIsJustAGap) {
  ImuStreamCheck c;
  std::vector<double> used;
  int restarts = 0;
  stream(&c, 100.0, 50, &used, &restarts);
  stream(&c, 100.545, 50, &used, &restarts);  // a 0.3 s gap
  EXPECT_EQ(restarts, 0);
  EXPECT_EQ(used.size(), 100u);
  EXPECT_EQ(c.missing(), 59u);
}

TEST(ImuStreamCheck, TwoWildStampsInARowAreBothDropped) {
  ImuStreamCheck c;
  std::vector<double> used;
  stream(&c, 100.0, 20, &used);
  EXPECT_TRUE(push(&c, 5000.0).empty());
  const auto first = push(&c, 3.0);  // far from both: the first is dropped, this one held
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].action, Action::kDrop);
  EXPECT_DOUBLE_EQ(first[0].sample.t_s, 5000.0);
  stream(&c, 100.1, 20, &used);
  EXPECT_EQ(c.wild(), 2u);
  EXPECT_EQ(used.size(), 40u);
}

TEST(ImuInbox, BoundedDropsTheOldestAndCountsThem) {
  ImuInbox inbox(100);
  for (int k = 0; k < 250; ++k) inbox.push(at(k * 0.005));
  EXPECT_EQ(inbox.takeOverflow(), 150u);
  EXPECT_EQ(inbox.takeOverflow(), 0u);  // counted once
  std::vector<ImuSample> out;
  inbox.drain(&out);
  ASSERT_EQ(out.size(), 100u);
  EXPECT_DOUBLE_EQ(out.front().t_s, 150 * 0.005);  // the newest 100 kept, in order
  EXPECT_DOUBLE_EQ(out.back().t_s, 249 * 0.005);
  EXPECT_TRUE(inbox.empty());
}
