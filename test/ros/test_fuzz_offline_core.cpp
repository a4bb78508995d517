// Fuzz of the offline core: the real EuRoC start (real frames, real IMU) through the same pieces the
// offline runner chains (IMU stream check, image stamp guard, Frontend, Estimator, reset on
// divergence), with more than 10,000 mutated messages mixed into it: NaN / inf / huge values,
// duplicated, reordered and far-jumping stamps, bursts and gaps of IMU; empty, wrong-size,
// wrong-type, black, saturated and noise images with good and bad stamps. Nothing may crash or come
// out non-finite, and on the good data that follows the filter must track, and start again from a
// new timeline.
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/frontend/frontend.h"
#include "mono_msckf/ros/imu_stream_check.h"
#include "mono_msckf/ros/time_guard.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

struct Counters {
  std::size_t outputs = 0, poses = 0, inits = 0, resets = 0, non_finite = 0, imu_used = 0, frames_used = 0;
};

// The offline runner's chain, message by message.
class CorePipeline {
 public:
  explicit CorePipeline(const CameraCalibration& calib) : calib_(calib) {
    options_.extrinsics = calib.extrinsics;
    estimator_ = std::make_unique<Estimator>(options_);
    restartFrontend();
  }

  void imu(const ImuSample& s) {
    checked_.clear();
    imu_check_.push(s, &checked_);
    for (const ImuStreamCheck::Result& r : checked_) {
      if (r.action == ImuStreamCheck::Action::kDrop) continue;
      if (r.action == ImuStreamCheck::Action::kRestart) {
        estimator_->reset();
        restartFrontend();
        ++c.resets;
      }
      frontend_->addImu(r.sample);
      std::string w;
      estimator_->addImu(r.sample, &w);
      ++c.imu_used;
      drain();
    }
  }

  void image(double t, const cv::Mat& img) {
    released_.clear();
    image_time_.push(img, t, &released_);
    for (const auto& r : released_) {
      if (r.verdict != TimeGuard<cv::Mat>::Verdict::kOk && r.verdict != TimeGuard<cv::Mat>::Verdict::kJumpBack &&
          r.verdict != TimeGuard<cv::Mat>::Verdict::kJumpAhead)
        continue;
      process(r.item, r.t_s);
    }
  }

  bool initialized() const { return estimator_->initialized(); }
  Counters c;

 private:
  void restartFrontend() {
    frontend_ = std::make_unique<Frontend>(calib_.cameraModel(), calib_.extrinsics, FrontendOptions());
  }

  void process(const cv::Mat& img, double t) {
    FeatureFrame frame;
    std::string w;
    if (!frontend_->process(img, t, &frame, &w)) return;
    for (const FeatureObservation& f : frame.features) {
      if (!f.uv_norm.allFinite() || !std::isfinite(f.px.x()) || !std::isfinite(f.px.y())) ++c.non_finite;
    }
    ++c.frames_used;
    EstimatorOutput out;
    estimator_->addFeatures(frame, &out, &w);
    handle(out);
    drain();
  }

  void drain() {
    EstimatorOutput out;
    while (estimator_->popOutput(&out)) handle(out);
  }

  void handle(const EstimatorOutput& out) {
    if (!out.frame_processed && out.health != Health::kDiverged) return;
    ++c.outputs;
    if (out.health == Health::kDiverged) {
      ++c.resets;
      estimator_->reset();
      return;
    }
    if (out.just_initialized) ++c.inits;
    if (!out.initialized) return;
    ++c.poses;
    if (!out.state.allFinite() || !out.P_imu.allFinite()) ++c.non_finite;
  }

  CameraCalibration calib_;
  EstimatorOptions options_;
  std::unique_ptr<Estimator> estimator_;
  std::unique_ptr<Frontend> frontend_;
  ImuStreamCheck imu_check_;
  std::vector<ImuStreamCheck::Result> checked_;
  TimeGuard<cv::Mat> image_time_;
  std::vector<TimeGuard<cv::Mat>::Released> released_;
};

// Mutated messages, from a seeded generator.
class Mutator {
 public:
  explicit Mutator(unsigned seed) : rng_(seed) {}

  // A bad IMU sample derived from the good sample s (the newest one fed).
  ImuSample imu(const ImuSample& s) {
    ImuSample m = s;
    const double kInf = std::numeric_limits<double>::infinity();
    switch (pick(9)) {
      case 0: m.accel_m_s2[pick(3)] = std::nan(""); break;
      case 1: m.gyro_rad_s[pick(3)] = pick(2) ? kInf : -kInf; break;
      case 2: m.accel_m_s2[pick(3)] = 1e30; break;   // beyond any sensor range
      case 3: m.gyro_rad_s[pick(3)] = -1e6; break;
      case 4: break;                                  // duplicated stamp
      case 5: m.t_s -= uniform(1e-4, 0.4); break;     // reordered / small step back
      case 6: m.t_s += (pick(2) ? 1.0 : -1.0) * std::pow(10.0, uniform(0.0, 9.0)); break;  // far jump
      case 7: m.t_s = pick(2) ? -uniform(0.0, 1e3) : std::nan(""); break;
      default: m.t_s = std::numeric_limits<double>::max(); break;
    }
    return m;
  }

  // A bad image and its stamp, around the stamp t of the next good frame.
  cv::Mat image(double t, double* stamp) {
    *stamp = t - 0.01;
    switch (pick(8)) {
      case 0: return cv::Mat();
      case 1: return cv::Mat(1 + pick(600), 1 + pick(800), CV_8UC1, cv::Scalar(128));
      case 2: return cv::Mat(480, 752, CV_16UC1, cv::Scalar(1000));
      case 3: return cv::Mat(480, 752, CV_32FC1, cv::Scalar(std::nan("")));
      case 4: return cv::Mat(480, 752, CV_8UC1, cv::Scalar(0));    // black (lens cap)
      case 5: return cv::Mat(480, 752, CV_8UC1, cv::Scalar(255));  // saturated
      case 6: {
        *stamp = pick(2) ? t + uniform(100.0, 1e6) : std::nan("");
        return cv::Mat(480, 752, CV_8UC1, cv::Scalar(90));
      }
      default: {
        cv::Mat noise(480, 752, CV_8UC1);
        cv::randu(noise, 0, 256);
        return noise;
      }
    }
  }

  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }

 private:
  std::mt19937 rng_;
};

}  // namespace

TEST(FuzzOfflineCore, MutatedMessagesAmongRealData) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames();
  ASSERT_GT(frames.t_s.size(), 90u) << "real EuRoC frames missing under " << test::eurocMavDir();
  const double clip = frames.t_s.back() - frames.t_s.front();
  const std::vector<ImuSample> imu = test::loadEurocImu(frames.t_s.front() - 0.5, frames.t_s.back() + 0.1);
  ASSERT_GT(imu.size(), 900u);
  CorePipeline pipe(test::eurocCalibration());
  Mutator mut(20261216);

  // Phase 1: the first 40 good frames, then phase 2: the rest with mutated messages between them.
  const std::size_t kClean = 40;
  const int kImuMutationsPerFrame = 170, kImageMutationsPerFrame = 20;
  std::size_t next_imu = 0, mutated = 0;
  bool initialized_before_fuzz = false;
  ImuSample last_good = imu.front();
  for (std::size_t i = 0; i < frames.t_s.size(); ++i) {
    const double t = frames.t_s[i];
    const bool fuzz = i >= kClean;
    for (; next_imu < imu.size() && imu[next_imu].t_s <= t; ++next_imu) {
      pipe.imu(imu[next_imu]);
      last_good = imu[next_imu];
      if (fuzz && mut.pick(8) == 0) {  // bursts: a run of bad samples right after a good one
        const int n = kImuMutationsPerFrame / 10;
        for (int k = 0; k < n; ++k, ++mutated) pipe.imu(mut.imu(last_good));
      }
    }
    if (fuzz) {
      for (int k = 0; k < kImuMutationsPerFrame; ++k, ++mutated) pipe.imu(mut.imu(last_good));
      for (int k = 0; k < kImageMutationsPerFrame; ++k, ++mutated) {
        double stamp = 0.0;
        const cv::Mat bad = mut.image(t, &stamp);
        pipe.image(stamp, bad);
      }
      // IMU gaps: now and then, a few good samples never arrive (before the next frame).
      if (mut.pick(10) == 0) next_imu += 1 + mut.pick(40);
    }
    if (i + 1 == kClean) initialized_before_fuzz = pipe.initialized();
    pipe.image(t, frames.images[i]);
  }
  const Counters during = pipe.c;
  // Phase 3: the whole clip again, 100 s later (a new timeline: the stream checks confirm the jump,
  // the pipeline restarts): it must initialize and track again.
  const double shift = 100.0;
  next_imu = 0;
  for (std::size_t i = 0; i < frames.t_s.size(); ++i) {
    const double t = frames.t_s[i];
    for (; next_imu < imu.size() && imu[next_imu].t_s <= t; ++next_imu) {
      ImuSample s = imu[next_imu];
      s.t_s += shift;
      pipe.imu(s);
    }
    pipe.image(t + shift, frames.images[i]);
  }
  const Counters after = pipe.c;
  std::printf("[figure] fuzz: %zu mutated messages among %zu frames and %zu IMU samples of real data (%.1f s); "
              "during: %zu poses, %zu initializations, %zu resets; replayed: %zu poses, %zu initializations; "
              "non-finite outputs %zu\n",
              mutated, frames.t_s.size(), imu.size(), clip, during.poses, during.inits, during.resets,
              after.poses - during.poses, after.inits - during.inits, after.non_finite);
  EXPECT_GE(mutated, 10000u);
  EXPECT_TRUE(initialized_before_fuzz) << "the clean start did not initialize";
  EXPECT_EQ(after.non_finite, 0u);
  EXPECT_GE(after.inits - during.inits, 1u) << "no initialization on the replayed clean clip";
  EXPECT_GE(after.poses - during.poses, 30u) << "the replayed clip is not tracked";
  EXPECT_TRUE(pipe.initialized());
}
