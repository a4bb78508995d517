// GyroBiasFeedback: the frame at t gets the back-end estimate of the frame lag_frames before it,
// whatever the order in which the estimates arrive relative to the front-end's frames (pipelined
// nodelets vs the serial offline runner).
#include <gtest/gtest.h>

#include "mono_msckf/core/frontend/gyro_bias_feedback.h"

using namespace mono_msckf;

namespace {
Vec3 biasOfFrame(int k) { return Vec3(0.001 * k, -0.002 * k, 0.07 + 0.0001 * k); }
double timeOfFrame(int k) { return 10.0 + 0.05 * k; }
}  // namespace

TEST(GyroBiasFeedback, SerialAndPipelinedOrdersGiveTheSameBiasPerFrame) {
  // Serial (offline): front-end k, then back-end k. Pipelined (nodelets): front-end k runs before
  // the back-end has finished k-1.
  GyroBiasFeedback serial(2), pipelined(2);
  std::vector<Vec3> a, b;
  for (int k = 0; k < 30; ++k) {
    a.push_back(serial.biasForFrame(timeOfFrame(k)));
    serial.addEstimate(timeOfFrame(k), biasOfFrame(k));
    if (k >= 1) pipelined.addEstimate(timeOfFrame(k - 1), biasOfFrame(k - 1));
    b.push_back(pipelined.biasForFrame(timeOfFrame(k)));
  }
  for (int k = 0; k < 30; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(a[k], b[k]);
    // Zero until an estimate two frames back exists, then exactly that frame's.
    EXPECT_EQ(a[k], k < 2 ? Vec3::Zero() : biasOfFrame(k - 2));
  }
  EXPECT_EQ(serial.estimatesUsed(), 28u);
}

TEST(GyroBiasFeedback, MissingEstimateKeepsTheOlderOneAndNonFiniteIsIgnored) {
  GyroBiasFeedback f(2);
  f.biasForFrame(timeOfFrame(0));
  f.addEstimate(timeOfFrame(0), biasOfFrame(0));
  f.biasForFrame(timeOfFrame(1));
  // Frame 1's estimate never comes (the back-end dropped it); frame 2's is NaN.
  f.addEstimate(timeOfFrame(2), Vec3(NAN, 0.0, 0.0));
  EXPECT_EQ(f.biasForFrame(timeOfFrame(2)), biasOfFrame(0));
  EXPECT_EQ(f.biasForFrame(timeOfFrame(3)), biasOfFrame(0));
  EXPECT_EQ(f.biasForFrame(timeOfFrame(4)), biasOfFrame(0));
}

TEST(GyroBiasFeedback, TimelineRestartForgetsHistoryAndTheBias) {
  GyroBiasFeedback f(2);
  for (int k = 0; k < 5; ++k) {
    f.biasForFrame(timeOfFrame(k));
    f.addEstimate(timeOfFrame(k), biasOfFrame(k));
  }
  EXPECT_EQ(f.biasForFrame(timeOfFrame(5)), biasOfFrame(3));
  // The bag is played again: times jump back. As in a fresh process: zero, then the new estimates
  // with the same lag (a replay must stay the same run as the offline runner's).
  EXPECT_EQ(f.biasForFrame(timeOfFrame(0)), Vec3::Zero());
  f.addEstimate(timeOfFrame(0), biasOfFrame(100));
  EXPECT_EQ(f.biasForFrame(timeOfFrame(1)), Vec3::Zero());
  EXPECT_EQ(f.biasForFrame(timeOfFrame(2)), biasOfFrame(100));
}
