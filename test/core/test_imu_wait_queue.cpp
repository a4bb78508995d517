// ImuWaitQueue: frames leave in order, covered ones as soon as the IMU reaches them, uncovered ones
// only once they waited longer than max_wait_s or overflow the capacity; a restart inside the
// callbacks (the queue cleared) is safe.
#include <gtest/gtest.h>

#include <vector>

#include "mono_msckf/core/imu/imu_wait_queue.h"

using namespace mono_msckf;

namespace {
using W = ImuWaitRelease;
struct Released {
  std::vector<int> ids;
  std::vector<W> why;
};

void releaseUpTo(ImuWaitQueue<int>* q, double imu_end, Released* r) {
  q->release([imu_end](const int& id) { return 0.05 * id <= imu_end; },
             [r](int&& id, W why) {
               r->ids.push_back(id);
               r->why.push_back(why);
             });
}
}  // namespace

TEST(ImuWaitQueue, CoveredFramesLeaveInOrderAndNoneOvertakes) {
  ImuWaitQueue<int> q(20, 1.0);
  for (int id = 0; id < 5; ++id) q.push(id, 0.05 * id);  // frame id at t = 0.05 id
  Released r;
  releaseUpTo(&q, 0.12, &r);  // IMU up to 0.12 s covers frames 0, 1, 2
  EXPECT_EQ(r.ids, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(r.why, (std::vector<W>{W::kCovered, W::kCovered, W::kCovered}));
  EXPECT_EQ(q.size(), 2u);
  // A predicate that covers frame 4 but not frame 3 releases nothing: frames never overtake.
  Released r2;
  q.release([](const int& id) { return id == 4; }, [&r2](int&& id, W w) { r2.ids.push_back(id), r2.why.push_back(w); });
  EXPECT_TRUE(r2.ids.empty());
}

TEST(ImuWaitQueue, UncoveredFramesLeaveAfterTheWaitOrBeyondTheCapacity) {
  ImuWaitQueue<int> q(20, 0.5);
  Released r;
  for (int id = 0; id <= 10; ++id) {  // no IMU at all; frame 10 is 0.5 s after frame 0: not more
    q.push(id, 0.05 * id);
    releaseUpTo(&q, -1.0, &r);
  }
  EXPECT_TRUE(r.ids.empty());
  q.push(11, 0.55);  // now frame 0 waited 0.55 s > 0.5 s
  releaseUpTo(&q, -1.0, &r);
  EXPECT_EQ(r.ids, (std::vector<int>{0}));
  EXPECT_EQ(r.why, (std::vector<W>{W::kWaitedTooLong}));

  ImuWaitQueue<int> small(3, 100.0);
  Released s;
  for (int id = 0; id < 6; ++id) {
    small.push(id, 0.05 * id);
    releaseUpTo(&small, -1.0, &s);
    EXPECT_LE(small.size(), 3u);
  }
  EXPECT_EQ(s.ids, (std::vector<int>{0, 1, 2}));  // the oldest, uncovered
  EXPECT_EQ(s.why, (std::vector<W>{W::kOverflow, W::kOverflow, W::kOverflow}));
  // Frames of a timeline the IMU has left (a newer stamp than the next frames, as after a bag loop)
  // never count as waited too long: they leave only by overflow, and the next timeline's follow.
  ImuWaitQueue<int> loop(3, 0.5);
  Released l;
  for (int id : {100, 101, 1, 2, 3, 4}) {
    loop.push(id, 0.05 * id);
    releaseUpTo(&loop, 0.3, &l);
  }
  EXPECT_EQ(l.ids, (std::vector<int>{100, 101, 1, 2, 3, 4}));
  EXPECT_EQ(l.why, (std::vector<W>{W::kOverflow, W::kOverflow, W::kCovered, W::kCovered, W::kCovered, W::kCovered}));
}

TEST(ImuWaitQueue, ClearingInsideTheCallbacksIsSafe) {
  ImuWaitQueue<int> q(20, 1.0);
  for (int id = 0; id < 4; ++id) q.push(id, 0.05 * id);
  std::vector<int> seen;
  q.release([&q](const int& id) {
              if (id == 2) q.clear();  // e.g. the IMU drained inside restarts the front-end
              return true;
            },
            [&seen](int&& id, W) { seen.push_back(id); });
  EXPECT_EQ(seen, (std::vector<int>{0, 1}));
  EXPECT_TRUE(q.empty());
  for (int id = 0; id < 4; ++id) q.push(id, 0.05 * id);
  seen.clear();
  q.release([](const int&) { return true; }, [&](int&& id, W) {
    seen.push_back(id);
    if (id == 1) q.clear();
  });
  EXPECT_EQ(seen, (std::vector<int>{0, 1}));
  EXPECT_TRUE(q.empty());
}
