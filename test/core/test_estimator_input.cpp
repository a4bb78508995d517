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
#include "mono_msckf/core/imu/imu_buffer.h"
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
  o.max_track_length = o.window.max_clones + 5;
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

// Frames arriving ahead of their IMU fill the pending queue beyond max_pending_frames: the oldest are
// dropped (with a warning each), and once the IMU arrives exactly the newest max_pending_frames are
// processed, in order.
TEST(EstimatorInput, PendingFrameQueueKeepsTheNewestUpToItsCap) {
  FeatureSimOptions so;
  so.duration_s = 3.0;
  const SimData d = simulate(so);
  EstimatorOptions o = defaultSimEstimatorOptions(so);
  o.max_pending_frames = 4;
  o.max_frame_imu_wait_s = 10.0;  // only the count cap applies here
  Estimator est(o);
  std::string w;
  std::size_t i = 0;
  while (d.imu[i].t_s <= d.frames[0].t_s) est.addImu(d.imu[i++], &w);
  ASSERT_TRUE(est.initialize(truthAt(d, d.frames[0].t_s), defaultP0(), &w)) << w;
  const std::size_t n_early = 12;  // frames 1..12 arrive before any of their IMU
  ASSERT_GT(d.frames.size(), n_early + 10);
  int drop_warnings = 0;
  for (std::size_t f = 1; f <= n_early; ++f) {
    EstimatorOutput out;
    w.clear();
    ASSERT_TRUE(est.addFeatures(d.frames[f], &out, &w)) << w;
    EXPECT_FALSE(out.frame_processed) << f;
    drop_warnings += w.find("the queue of frames waiting for their IMU is full") != std::string::npos;
  }
  EXPECT_EQ(drop_warnings, static_cast<int>(n_early - o.max_pending_frames));
  EstimatorOutput none;
  EXPECT_FALSE(est.popOutput(&none));  // nothing processed without IMU
  while (d.imu[i].t_s < d.frames[n_early].t_s + 0.01) est.addImu(d.imu[i++], &w);
  std::vector<double> processed_t;
  EstimatorOutput out;
  while (est.popOutput(&out)) {
    EXPECT_TRUE(out.frame_processed);
    EXPECT_EQ(out.health, Health::kOk) << out.health_message;
    processed_t.push_back(out.frame_t_s);
  }
  ASSERT_EQ(processed_t.size(), o.max_pending_frames);
  for (std::size_t k = 0; k < processed_t.size(); ++k)  // the newest, oldest first; the oldest dropped
    EXPECT_EQ(processed_t[k], d.frames[n_early - o.max_pending_frames + 1 + k].t_s) << k;
  // With the queue empty again the next frame with its IMU is processed at once.
  while (d.imu[i - 1].t_s < d.frames[n_early + 1].t_s) est.addImu(d.imu[i++], &w);
  EstimatorOutput next;
  ASSERT_TRUE(est.addFeatures(d.frames[n_early + 1], &next, &w)) << w;
  EXPECT_TRUE(next.frame_processed);
  EXPECT_EQ(next.health, Health::kOk) << next.health_message;
}

// IMU without frames overfills the estimator's buffer (imu_buffer_capacity): the oldest samples go.
// Seen through the public API: a frame just older than the oldest kept sample is refused, one just
// newer is accepted but cannot be propagated to (the samples since the state time were dropped),
// while the same stream with a larger buffer is processed normally. ImuBuffer itself counts the
// overflow.
TEST(EstimatorInput, ImuBufferKeepsTheNewestUpToItsCap) {
  FeatureSimOptions so;
  so.duration_s = 3.0;
  const SimData d = simulate(so);
  const std::size_t cap = 100, n_after = 300;  // 1.5 s at 200 Hz after the initial state
  struct Run {
    bool older_refused = false, newer_processed = false, processed_ok = false;
    std::string older_warning, health_message;
  };
  std::size_t n_fed = 0;
  auto run = [&](std::size_t capacity) {
    EstimatorOptions o = defaultSimEstimatorOptions(so);
    o.imu_buffer_capacity = capacity;
    Estimator est(o);
    std::string w;
    std::size_t i = 0;
    while (d.imu[i].t_s <= d.frames[0].t_s) est.addImu(d.imu[i++], &w);
    EXPECT_TRUE(est.initialize(truthAt(d, d.frames[0].t_s), defaultP0(), &w)) << w;
    const std::size_t end = i + n_after;
    while (i < end) EXPECT_TRUE(est.addImu(d.imu[i++], &w)) << w;
    n_fed = i;
    ImuState fast;
    EXPECT_TRUE(est.latestImuState(&fast));
    EXPECT_NEAR(fast.t_s, d.imu[i - 1].t_s, 1e-12);
    const double oldest_kept_t = d.imu[i - cap].t_s;  // with capacity == cap
    Run r;
    FeatureFrame older = d.frames[1], newer = d.frames[1];
    older.t_s = oldest_kept_t - 1e-4;
    newer.t_s = oldest_kept_t + 1e-4;
    EstimatorOutput out;
    const bool older_ok = est.addFeatures(older, &out, &r.older_warning);
    r.older_refused = !older_ok && !out.frame_processed;  // dropped on arrival, never reached the filter
    w.clear();
    est.addFeatures(newer, &out, &w);
    r.newer_processed = out.frame_processed;  // reached the filter (not refused as older)
    r.processed_ok = out.frame_processed && out.health == Health::kOk;
    r.health_message = out.health_message;
    return r;
  };
  const Run small = run(cap);
  EXPECT_TRUE(small.older_refused);
  EXPECT_NE(small.older_warning.find("older than the buffered IMU"), std::string::npos) << small.older_warning;
  EXPECT_TRUE(small.newer_processed);
  EXPECT_FALSE(small.processed_ok);
  EXPECT_NE(small.health_message.find("propagation failed"), std::string::npos) << small.health_message;
  const Run large = run(10 * cap);
  EXPECT_FALSE(large.older_refused) << large.older_warning;
  EXPECT_TRUE(large.processed_ok) << large.health_message;

  ImuBuffer buf(cap);
  for (std::size_t k = 0; k < n_fed; ++k) ASSERT_EQ(buf.push(d.imu[k]), ImuPushResult::kAccepted);
  EXPECT_EQ(buf.size(), cap);
  EXPECT_EQ(buf.overflowCount(), n_fed - cap);
  EXPECT_EQ(buf.front().t_s, d.imu[n_fed - cap].t_s);
  EXPECT_EQ(buf.back().t_s, d.imu[n_fed - 1].t_s);
}

TEST(EstimatorInput, DetectsDivergence) {
  EstimatorOptions o;
  FilterState s;
  s.estimate_extrinsics = o.estimate_extrinsics;
  s.P = Eigen::MatrixXd::Identity(s.dim(), s.dim()) * 1e-4;
  std::string msg;
  EXPECT_EQ(checkHealth(s, o.health_limits, &msg), Health::kOk) << msg;
  FilterState bad = s;
  bad.imu.v_b_in_w = Vec3(100, 0, 0);
  EXPECT_EQ(checkHealth(bad, o.health_limits, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("speed"), std::string::npos);
  bad = s;
  bad.imu.bg_rad_s = Vec3(0, 1.0, 0);
  EXPECT_EQ(checkHealth(bad, o.health_limits, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("gyro bias"), std::string::npos);
  bad = s;
  bad.imu.ba_m_s2 = Vec3(0, 0, 5.0);
  EXPECT_EQ(checkHealth(bad, o.health_limits, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("accel bias"), std::string::npos);
  bad = s;
  bad.imu.p_b_in_w.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(checkHealth(bad, o.health_limits, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("non-finite"), std::string::npos);
  bad = s;
  bad.P(3, 4) = bad.P(4, 3) = 1.0;  // indefinite
  EXPECT_EQ(checkHealth(bad, o.health_limits, &msg), Health::kDiverged);
  EXPECT_NE(msg.find("positive"), std::string::npos);
  bad = s;
  bad.P(3, 4) = bad.P(4, 3) = 1.001e-4;  // correlation 1.001: only just indefinite, still caught
  EXPECT_EQ(checkHealth(bad, o.health_limits, &msg), Health::kDiverged);
  {
    // Singular but PSD, variances from 1e-10 to 1 (a converged t_d beside a wide position prior), with
    // an exact copy of a block (a clone right after augmentation): not flagged.
    FilterState wide = s;
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(wide.dim(), wide.dim());
    Eigen::VectorXd scale(wide.dim());
    for (int i = 0; i < wide.dim(); ++i) scale(i) = std::pow(10.0, -5.0 * (i % 3));  // std 1, 1e-5, 1e-10
    A = scale.asDiagonal() * A;
    Eigen::MatrixXd P = A * A.transpose();
    P.row(wide.dim() - 1) = P.row(0);
    P.col(wide.dim() - 1) = P.col(0);
    P(wide.dim() - 1, wide.dim() - 1) = P(0, 0);
    wide.P = 0.5 * (P + P.transpose());
    EXPECT_EQ(checkHealth(wide, o.health_limits, &msg), Health::kOk) << msg;
  }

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

// A bag looped: the IMU restart reset the filter, then a frame of the old loop (delayed by the
// front-end) arrived. Without restartFrameTimeline() every frame of the new loop is refused as out
// of order (the soak showed 34,728 of 40,315 frames lost that way); with it the filter starts.
TEST(EstimatorInput, StaleFrameOfAnOldTimelineIsForgottenOnRestart) {
  EstimatorOptions eo;
  Estimator est(eo);
  std::string w;
  auto imuAt = [](double t) {
    ImuSample s;
    s.t_s = t;
    s.accel_m_s2 = Vec3(0.0, 0.0, 9.81);
    return s;
  };
  auto stillFrameAt = [](double t) {
    FeatureFrame f;
    f.t_s = t;
    for (int i = 0; i < 80; ++i) {
      FeatureObservation o;
      o.id = static_cast<std::uint64_t>(i + 1);
      o.px = Eigen::Vector2f(30.0f + (37 * i) % 690, 30.0f + (53 * i) % 420);
      o.uv_norm = Eigen::Vector2d((o.px.x() - 376.0) / 460.0, (o.px.y() - 240.0) / 460.0);
      f.features.push_back(o);
    }
    f.num_tracked = 80;
    f.max_displacement_px = 0.0;
    return f;
  };
  int k = 0;
  for (; k <= 100; ++k) ASSERT_TRUE(est.addImu(imuAt(0.005 * k), &w)) << w;
  EstimatorOutput out;
  ASSERT_TRUE(est.addFeatures(stillFrameAt(57.3), &out, &w));  // the old loop's frame: queued
  EXPECT_FALSE(out.frame_processed);
  EXPECT_FALSE(est.addFeatures(stillFrameAt(0.25), &out, &w)) << "a new-loop frame is out of order";
  ASSERT_TRUE(est.restartFrameTimeline());
  bool initialized = false;
  int frames = 0;
  for (double t = 0.30; t < 3.0 && !initialized; t += 0.05, ++frames) {
    for (; 0.005 * k <= t + 1e-9; ++k) ASSERT_TRUE(est.addImu(imuAt(0.005 * k), &w)) << w;
    ASSERT_TRUE(est.addFeatures(stillFrameAt(t), &out, &w)) << w;
    while (est.popOutput(&out)) {
    }
    initialized = est.initialized();
  }
  EXPECT_TRUE(initialized);
  EXPECT_LE(frames, eo.static_init.min_frames + 1);
  EXPECT_FALSE(est.restartFrameTimeline()) << "refused once initialized";
}
