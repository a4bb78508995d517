// CallbackGate (ros/callback_gate.h): what the nodelets' destructors rely on to never free members
// under a callback that is still running.
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/ros/callback_gate.h"

using mono_msckf::CallbackGate;

TEST(CallbackGate, HandsOutPassesUntilClosedAndNoneAfter) {
  CallbackGate gate;
  {
    const CallbackGate::Pass a = gate.enter();
    const CallbackGate::Pass b = gate.enter();
    EXPECT_TRUE(a);
    EXPECT_TRUE(b);
    EXPECT_EQ(gate.inside(), 2u);
  }
  EXPECT_EQ(gate.inside(), 0u);
  gate.close();
  const CallbackGate::Pass late = gate.enter();
  EXPECT_FALSE(late);
  EXPECT_EQ(gate.inside(), 0u);
  gate.close();  // idempotent, returns at once
}

TEST(CallbackGate, AMovedPassLeavesOnce) {
  CallbackGate gate;
  {
    CallbackGate::Pass a = gate.enter();
    CallbackGate::Pass b(std::move(a));
    EXPECT_FALSE(a);  // NOLINT(bugprone-use-after-move): the moved-from pass must be empty
    EXPECT_TRUE(b);
    EXPECT_EQ(gate.inside(), 1u);
  }
  EXPECT_EQ(gate.inside(), 0u);
}

// close() must not return while a callback still holds its pass: the "callback" writes after a
// delay and only then releases; close() must observe that write.
TEST(CallbackGate, CloseWaitsForTheCallbackInProgress) {
  for (const int delay_ms : {0, 20, 100}) {
    CallbackGate gate;
    std::atomic<bool> entered{false};
    int written = 0;  // deliberately not atomic: ordered by the gate alone (TSan would flag it otherwise)
    std::thread callback([&] {
      const CallbackGate::Pass pass = gate.enter();
      ASSERT_TRUE(pass);
      entered = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
      written = 1;
    });
    while (!entered) std::this_thread::yield();
    gate.close();
    EXPECT_EQ(written, 1) << "close() returned before the callback released its pass (delay " << delay_ms << " ms)";
    EXPECT_EQ(gate.inside(), 0u);
    callback.join();
  }
}

// Many callbacks entering and leaving while the gate closes: when close() returns, none is inside
// and none gets in afterwards.
TEST(CallbackGate, NoCallbackInsideOrAdmittedAfterClose) {
  CallbackGate gate;
  std::atomic<bool> closed{false};
  std::atomic<int> inside{0}, admitted_after_close{0}, admitted{0};
  std::atomic<int> max_inside_after_close{0};
  std::vector<std::thread> callbacks;
  for (int t = 0; t < 4; ++t)
    callbacks.emplace_back([&] {
      for (int i = 0; i < 20000; ++i) {
        const bool was_closed = closed;
        const CallbackGate::Pass pass = gate.enter();
        if (!pass) continue;
        if (was_closed) ++admitted_after_close;
        ++admitted;
        ++inside;
        --inside;
      }
    });
  while (admitted < 1000) std::this_thread::yield();
  gate.close();
  closed = true;
  max_inside_after_close = inside.load();
  for (std::thread& c : callbacks) c.join();
  EXPECT_EQ(max_inside_after_close.load(), 0);
  EXPECT_EQ(admitted_after_close.load(), 0);
  EXPECT_EQ(gate.inside(), 0u);
  EXPECT_GE(admitted.load(), 1000);
}
