// Bad input, queueing, bounded buffers, options validation and divergence detection.
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/health.h"
#include "mono_msckf/core/filter/state.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {
Mat15 defaultP0() {
  Mat15 P = Mat15::Identity() * 1e-4;
  return P;
}
}  // namespace

TEST(EstimatorInput, OptionsValidateNamesTheParameter) {
  EstimatorOptions o;
  EXPECT_EQ(o.validate(), "");
  std::ostringstream os;
  o.print(os);
  EXPECT_NE(os.str().find("max_clones"), std::string::npos);
  o.max_track_length = o.max_clones + 5;
  EXPECT_NE(o.validate().find("max_track_length"), std::string::npos);
  EXPECT_THROW(Estimator e(o), std::invalid_argument);
  o = EstimatorOptions();
  o.pixel_noise_std_px = -1.0;
  EXPECT_NE(o.validate().find("pixel_noise_std_px"), std::string::npos);
  o = EstimatorOptions();
  o.propagator.noise.gyro_noise_density = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(o.validate().find("gyroscope_noise_density"), std::string::npos);
}

TEST(EstimatorInput, RejectsBadImuAndFrames) {
  Estimator est{EstimatorOptions()};
  std::string w;
  ImuSample s;
  s.t_s = 1.0;
  s.accel_m_s2 = Vec3(0, 0, 9.81);
  EXPECT_TRUE(est.addImu(s, &w));
  EXPECT_FALSE(est.addImu(s, &w));  // duplicate
  EXPECT_NE(w.find("not increasing"), std::string::npos);
  s.t_s = 0.5;
  EXPECT_FALSE(est.addImu(s, &w));  // backwards
  s.t_s = 1.1;
  s.gyro_rad_s.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(est.addImu(s, &w));
  EXPECT_NE(w.find("non-finite"), std::string::npos);
  FeatureFrame f;
  f.t_s = 0.9;
  EstimatorOutput out;
  EXPECT_TRUE(est.addFeatures(f, &out, &w));
  EXPECT_FALSE(est.addFeatures(f, &out, &w));  // duplicate frame time
  EXPECT_NE(w.find("not increasing"), std::string::npos);
  f.t_s = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(est.addFeatures(f, &out, &w));
  EXPECT_FALSE(est.initialized());
  ImuState x;
  EXPECT_FALSE(est.latestImuState(&x));
}

TEST(EstimatorInput, FrameBeforeItsImuIsQueuedThenProcessed) {
  FeatureSimOptions so;
  so.duration_s = 3.0;
  const SimData d = simulate(so);
  Estimator est(defaultSimEstimatorOptions(so));
  std::string w;
  std::size_t i = 0;
  while (d.imu[i].t_s <= d.frames[0].t_s) est.addImu(d.imu[i++], &w);
  ImuState x0 = truthAt(d, d.frames[0].t_s);
  ASSERT_TRUE(est.initialize(x0, defaultP0(), &w));
  int processed_in_add = 0, processed_later = 0;
  for (std::size_t f = 1; f < d.frames.size(); ++f) {
    // IMU lags the image: feed only up to 10 ms before the frame, then the frame, then the rest.
    while (d.imu[i].t_s < d.frames[f].t_s - 0.01) est.addImu(d.imu[i++], &w);
    EstimatorOutput out;
    ASSERT_TRUE(est.addFeatures(d.frames[f], &out, &w));
    if (out.frame_processed) ++processed_in_add;
    while (d.imu[i].t_s < d.frames[f].t_s + 0.01) est.addImu(d.imu[i++], &w);
    EstimatorOutput later;
    while (est.popOutput(&later)) {
      ++processed_later;
      EXPECT_EQ(later.health, Health::kOk) << later.health_message;
    }
  }
  EXPECT_EQ(processed_in_add, 0);
  EXPECT_EQ(processed_later, static_cast<int>(d.frames.size()) - 1);
  ImuState fast;
  ASSERT_TRUE(est.latestImuState(&fast));
  EXPECT_NEAR(fast.t_s, d.imu[i - 1].t_s, 1e-12);
  const ImuState gt = d.imu_truth[i - 1];
  EXPECT_LT((fast.p_b_in_w - gt.p_b_in_w).norm(), 0.05);
}

TEST(EstimatorInput, BuffersStayBounded) {
  EstimatorOptions o;
  o.imu_buffer_capacity = 100;
  o.max_pending_frames = 3;
  Estimator est(o);
  std::string w;
  // Frames far ahead of the IMU: the pending queue must stay bounded.
  for (int k = 0; k < 50; ++k) {
    FeatureFrame f;
    f.t_s = 100.0 + k * 0.05;
    EstimatorOutput out;
    est.addFeatures(f, &out, &w);
  }
  for (int k = 0; k < 1000; ++k) {
    ImuSample s;
    s.t_s = k * 0.005;
    s.accel_m_s2 = Vec3(0, 0, 9.81);
    est.addImu(s, &w);
  }
  EstimatorOutput out;
  int n = 0;
  while (est.popOutput(&out)) ++n;
  EXPECT_EQ(n, 0);  // no IMU reached the frames: nothing processed, nothing leaked
}

TEST(EstimatorInput, DetectsDivergence) {
  EstimatorOptions o;
  FilterState s;
  s.estimate_extrinsics = o.estimate_extrinsics;
  s.P = Eigen::MatrixXd::Identity(s.dim(), s.dim()) * 1e-4;
  std::string msg;
  EXPECT_EQ(checkHealth(s, o, &msg), Health::kOk) << msg;
  FilterState bad = s;
  bad.imu.v_b_in_w = Vec3(100, 0, 0);
  EXPECT_EQ(checkHealth(bad, o, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("speed"), std::string::npos);
  bad = s;
  bad.imu.bg_rad_s = Vec3(0, 1.0, 0);
  EXPECT_EQ(checkHealth(bad, o, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("gyro bias"), std::string::npos);
  bad = s;
  bad.imu.ba_m_s2 = Vec3(0, 0, 5.0);
  EXPECT_EQ(checkHealth(bad, o, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("accel bias"), std::string::npos);
  bad = s;
  bad.imu.p_b_in_w.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(checkHealth(bad, o, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("non-finite"), std::string::npos);
  bad = s;
  bad.P(3, 4) = bad.P(4, 3) = 1.0;  // indefinite
  EXPECT_EQ(checkHealth(bad, o, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("positive"), std::string::npos);

  // End to end: an IMU with a wrong accelerometer scale (x3) drives the filter to a limit;
  // the estimator reports kDiverged and recovers after reset().
  FeatureSimOptions so;
  so.duration_s = 20.0;
  SimData d = simulate(so);
  for (auto& imu : d.imu) imu.accel_m_s2 *= 3.0;
  Estimator est(defaultSimEstimatorOptions(so));
  std::string w;
  std::size_t i = 0;
  while (d.imu[i].t_s <= d.frames[0].t_s) est.addImu(d.imu[i++], &w);
  ASSERT_TRUE(est.initialize(truthAt(d, d.frames[0].t_s), defaultP0(), &w));
  bool diverged = false;
  std::string why;
  for (std::size_t f = 1; f < d.frames.size() && !diverged; ++f) {
    while (i < d.imu.size() && d.imu[i - 1].t_s < d.frames[f].t_s) est.addImu(d.imu[i++], &w);
    EstimatorOutput out;
    est.addFeatures(d.frames[f], &out, &w);
    if (out.health == Health::kDiverged) {
      diverged = true;
      why = out.health_message;
    }
  }
  std::printf("[divergence] x3 accelerometer scale detected: %s\n", why.c_str());
  EXPECT_TRUE(diverged);
  est.reset();
  EXPECT_FALSE(est.initialized());
}
