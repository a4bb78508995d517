// The stream checks shared by both nodelets and the offline runner: drops, lone wild stamps, a
// confirmed jump of the timeline, gaps, counters; the bounded IMU inbox, the intake that joins the
// two, and the frame streams' stamp check.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/ros/frame_stamp_check.h"
#include "mono_msckf/ros/imu_inbox.h"
#include "mono_msckf/ros/imu_intake.h"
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

TEST(ImuIntake, DrainsThroughTheChecksAndCountsTheOverflow) {
  ImuIntake intake;
  intake.configure(100, TimeGuardOptions(), 200.0);
  for (int k = 0; k < 150; ++k) intake.push(at(10.0 + k * 0.005));
  intake.push(at(10.0 + 149 * 0.005));  // a duplicate stamp
  EXPECT_TRUE(intake.waiting());
  std::vector<double> used;
  int drops = 0;
  const auto handle = [&](const ImuStreamCheck::Result& r) {
    if (r.action == Action::kDrop) ++drops;
    else used.push_back(r.sample.t_s);
  };
  EXPECT_EQ(intake.drain(handle), 51u);  // 151 pushed into 100 places
  EXPECT_FALSE(intake.waiting());
  EXPECT_EQ(intake.drain(handle), 0u);
  EXPECT_EQ(intake.overflowTotal(), 51u);
  ASSERT_EQ(used.size(), 99u);  // the newest 100, less the duplicate
  EXPECT_EQ(drops, 1);
  EXPECT_EQ(intake.check().dropped(), 1u);
  EXPECT_DOUBLE_EQ(used.front(), 10.0 + 51 * 0.005);
}

namespace {
using FrameCheck = FrameStampCheck<int>;
using FrameAction = FrameCheck::Action;

std::vector<FrameCheck::Result> pushFrame(FrameCheck* c, int id, double t, std::size_t imu_restarts) {
  std::vector<FrameCheck::Result> out;
  c->push(id, t, imu_restarts, 20.0, &out);
  return out;
}
}  // namespace

TEST(FrameStampCheck, GapsDropsAndJumpsBackWithAndWithoutTheImu) {
  FrameCheck c;
  int id = 0;
  for (int k = 0; k < 5; ++k) {
    const auto r = pushFrame(&c, id++, 100.0 + 0.05 * k, 0);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(r[0].action, FrameAction::kUse);
    EXPECT_TRUE(r[0].message.empty());
    EXPECT_EQ(r[0].missing, 0);
  }
  auto r = pushFrame(&c, id++, 100.35, 0);  // 100.25 and 100.30 never came
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].action, FrameAction::kUse);
  EXPECT_EQ(r[0].missing, 2);
  EXPECT_NEAR(r[0].gap_s, 0.15, 1e-9);
  r = pushFrame(&c, id++, 100.35, 0);  // duplicate
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].action, FrameAction::kDrop);
  EXPECT_FALSE(r[0].message.empty());
  EXPECT_EQ(c.missing(), 2u);

  // The bag loops: the first frame of the confirmed earlier timeline restarts the consumer...
  std::vector<FrameCheck::Result> all;
  for (int k = 0; k < 5; ++k)
    for (auto& x : pushFrame(&c, id++, 50.0 + 0.05 * k, 0)) all.push_back(x);
  ASSERT_EQ(all.size(), 5u);  // held until confirmed, then released: none lost
  EXPECT_EQ(all[0].action, FrameAction::kRestart);
  EXPECT_EQ(all[0].item, 7);
  EXPECT_FALSE(all[0].message.empty());
  for (std::size_t k = 1; k < all.size(); ++k) EXPECT_EQ(all[k].action, FrameAction::kUse);

  // ...unless the IMU stream restarted for the same jump (its restart count moved).
  all.clear();
  for (int k = 0; k < 5; ++k)
    for (auto& x : pushFrame(&c, id++, 10.0 + 0.05 * k, 1)) all.push_back(x);
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all[0].action, FrameAction::kAfterImuRestart);
  // A later jump back without a further IMU restart is the consumer's to answer again.
  all.clear();
  for (int k = 0; k < 5; ++k)
    for (auto& x : pushFrame(&c, id++, 1.0 + 0.05 * k, 1)) all.push_back(x);
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all[0].action, FrameAction::kRestart);
}

TEST(FrameStampCheck, OutageIsUsedWithAMessageAndALoneWildStampDropped) {
  FrameCheck c;
  for (int k = 0; k < 5; ++k) pushFrame(&c, k, 100.0 + 0.05 * k, 0);
  EXPECT_TRUE(pushFrame(&c, 5, 1100.0, 0).empty());  // held
  auto r = pushFrame(&c, 6, 100.25, 0);              // the stream goes on: the held one was wild
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].action, FrameAction::kDrop);
  EXPECT_EQ(r[0].item, 5);
  EXPECT_EQ(r[1].action, FrameAction::kUse);
  std::vector<FrameCheck::Result> all;
  for (int k = 0; k < 5; ++k)
    for (auto& x : pushFrame(&c, 10 + k, 103.0 + 0.05 * k, 0)) all.push_back(x);
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all[0].action, FrameAction::kUse);  // an outage: nothing to restart
  EXPECT_FALSE(all[0].message.empty());
  EXPECT_EQ(all[0].missing, 0);  // a confirmed jump is not counted as missing frames
}
