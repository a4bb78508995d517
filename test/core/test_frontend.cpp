// The whole front-end: the real EuRoC sequence with its real IMU, a rotating sequence made of
// rotation warps of a real frame (true positions known) with a synthetic gyro, and bad input.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "mono_msckf/core/frontend/frontend.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {

struct Fixture {
  CameraCalibration calib = test::eurocCalibration();
  CameraModel cam = calib.cameraModel();
};

// Feeds IMU samples up to time t.
void feedImuUntil(Frontend* fe, const std::vector<ImuSample>& imu, std::size_t* next, double t) {
  while (*next < imu.size() && imu[*next].t_s <= t + 1e-9) fe->addImu(imu[(*next)++]);
}

}  // namespace

TEST(Frontend, TracksTheRealEurocSequence) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  Fixture f;
  const test::EurocFrames frames = test::loadEurocFrames();
  ASSERT_GE(frames.images.size(), 90u);
  const std::vector<ImuSample> imu = test::loadEurocImu(frames.t_s.front() - 0.1, frames.t_s.back() + 0.1);
  ASSERT_GT(imu.size(), 800u);
  FrontendOptions opt;
  ASSERT_EQ(opt.validate(), "");
  Frontend fe(f.cam, f.calib.extrinsics, opt);
  std::size_t next_imu = 0;
  std::set<std::uint64_t> dead, alive;
  std::map<std::uint64_t, int> length;
  std::vector<double> survival;
  int warnings = 0, ambiguous = 0, observations = 0;
  double max_uv_err = 0.0;
  std::size_t prev_count = 0;
  for (std::size_t k = 0; k < frames.images.size(); ++k) {
    feedImuUntil(&fe, imu, &next_imu, frames.t_s[k] + 0.01);  // the gyro slightly ahead, as in a live system
    FeatureFrame out;
    std::string warning;
    ASSERT_TRUE(fe.process(frames.images[k], frames.t_s[k], &out, &warning));
    if (!warning.empty()) {
      ++warnings;
      std::printf("warning at frame %zu: %s\n", k, warning.c_str());
    }
    EXPECT_DOUBLE_EQ(out.t_s, frames.t_s[k]);
    if (k > 0 && prev_count > 0) survival.push_back(static_cast<double>(out.num_tracked) / prev_count);
    std::set<std::uint64_t> now;
    for (const auto& o : out.features) {
      EXPECT_TRUE(now.insert(o.id).second) << "duplicate id " << o.id;
      EXPECT_EQ(dead.count(o.id), 0u) << "id reused " << o.id;
      const auto it = length.find(o.id);
      EXPECT_EQ(o.track_length, it == length.end() ? 1 : it->second + 1);
      EXPECT_EQ(o.gate == GateResult::kNew, o.track_length == 1);
      length[o.id] = o.track_length;
      Eigen::Vector2d uv;
      ASSERT_TRUE(f.cam.undistort(o.px.cast<double>(), &uv));
      max_uv_err = std::max(max_uv_err, (uv - o.uv_norm).norm() * f.cam.fx());
      ambiguous += o.gate == GateResult::kAmbiguousInlier;
      ++observations;
    }
    for (std::uint64_t id : alive)
      if (!now.count(id)) dead.insert(id);
    alive = now;
    prev_count = out.features.size();
    EXPECT_GE(out.timings.total_ms, out.timings.track_ms);
  }
  double mean = 0.0, worst = 1.0;
  for (double s : survival) {
    mean += s;
    worst = std::min(worst, s);
  }
  mean /= survival.size();
  std::printf("[measured] real EuRoC V1_01 (95 frames, static scene, spinning rotors): track survival frame to frame "
              "mean %.1f%%, worst %.1f%%; %zu ids in all; %d ambiguous-inlier observations of %d; %d warnings; "
              "uv_norm vs undistort(px) max %.2g px\n",
              100 * mean, 100 * worst, dead.size() + alive.size(), ambiguous, observations, warnings, max_uv_err);
  EXPECT_GE(mean, 0.95);
  EXPECT_GE(worst, 0.8);
  EXPECT_EQ(warnings, 0);
  EXPECT_LT(max_uv_err, 1e-3);
}

namespace {

// Rotating sequence: frame k = base warped by R_0k = Exp(k * dphi_c). Returns survival and errors.
struct SpinResult {
  double survival = 0.0;
  std::vector<double> errors_px;
  int lost_klt = 0, ransac_rejected = 0, gate_rejected = 0;
};

SpinResult runSpin(bool use_gyro, double deg_per_frame, int nframes) {
  Fixture f;
  const test::EurocFrames frames = test::loadEurocFrames(1);
  const cv::Mat& base = frames.images.at(0);
  FrontendOptions opt;
  opt.use_gyro_prediction = use_gyro;
  Frontend fe(f.cam, f.calib.extrinsics, opt);
  const Mat3 R_b_c = f.calib.extrinsics.q_b_c.toRotationMatrix();
  const double dt = 0.05;
  const Vec3 omega_c = Vec3(0.15, 1.0, 0.1).normalized() * (deg_per_frame * M_PI / 180.0) / dt;  // rad/s, camera frame
  const Vec3 omega_b = R_b_c * omega_c;
  const double t0 = 100.0;
  for (int i = 0; i <= nframes * 10; ++i) {  // 200 Hz
    ImuSample s;
    s.t_s = t0 + i * 0.005;
    s.gyro_rad_s = omega_b;
    s.accel_m_s2 = Vec3(0, 0, 9.81);
    fe.addImu(s);
  }
  std::map<std::uint64_t, std::pair<int, cv::Point2f>> first;  // id -> (frame, px)
  SpinResult r;
  double surv = 0.0;
  int surv_n = 0;
  std::size_t prev = 0;
  for (int k = 0; k < nframes; ++k) {
    const Mat3 R_0k = expSO3(omega_c * dt * k);
    const cv::Mat img = k == 0 ? base : test::warpByRotation(base, f.cam, R_0k, 1.0, 1000 + k);
    FeatureFrame out;
    std::string warning;
    EXPECT_TRUE(fe.process(img, t0 + k * dt, &out, &warning));
    if (k > 0 && prev > 0) {
      surv += static_cast<double>(out.num_tracked) / prev;
      ++surv_n;
    }
    prev = out.features.size();
    for (const auto& d : fe.debug().tracks) {
      r.lost_klt += d.status == DebugTrack::Status::kLostKlt;
      r.ransac_rejected += d.status == DebugTrack::Status::kRansacOutlier;
      r.gate_rejected += d.status == DebugTrack::Status::kGateOutlier;
    }
    for (const auto& o : out.features) {
      const cv::Point2f px(o.px.x(), o.px.y());
      auto it = first.find(o.id);
      if (it == first.end()) {
        first[o.id] = {k, px};
        continue;
      }
      // Truth: the first observation carried through the known rotations.
      const Mat3 R_0j = expSO3(omega_c * dt * it->second.first);
      cv::Point2f truth;
      if (test::trueWarpedPosition(f.cam, R_0j.transpose() * R_0k, it->second.second, &truth))
        r.errors_px.push_back(std::hypot(truth.x - px.x, truth.y - px.y));
    }
  }
  r.survival = surv / std::max(1, surv_n);
  return r;
}

}  // namespace

// The offline runner prepares frame k+1 on its decoding thread while the front-end tracks frame k:
// the two halves, run that way, must give exactly what process(image) gives.
TEST(Frontend, PreparedAheadOnAnotherThreadIsTheSameFrame) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  Fixture f;
  const test::EurocFrames frames = test::loadEurocFrames(40);
  ASSERT_GE(frames.images.size(), 40u);
  const std::vector<ImuSample> imu = test::loadEurocImu(frames.t_s.front() - 0.1, frames.t_s.back() + 0.1);
  Frontend whole(f.cam, f.calib.extrinsics, FrontendOptions());
  Frontend halves(f.cam, f.calib.extrinsics, FrontendOptions());
  std::size_t next_whole = 0, next_halves = 0;
  std::vector<PreparedImage> prepared(frames.images.size());
  std::atomic<std::size_t> ready{0};
  std::thread preparer([&] {  // runs ahead of process() below, concurrently with it
    for (std::size_t k = 0; k < frames.images.size(); ++k) {
      halves.prepare(frames.images[k], &prepared[k]);
      ready.store(k + 1, std::memory_order_release);
    }
  });
  std::size_t compared = 0;
  for (std::size_t k = 0; k < frames.images.size(); ++k) {
    while (ready.load(std::memory_order_acquire) <= k) std::this_thread::yield();
    feedImuUntil(&whole, imu, &next_whole, frames.t_s[k] + 0.01);
    feedImuUntil(&halves, imu, &next_halves, frames.t_s[k] + 0.01);
    FeatureFrame a, b;
    std::string wa, wb;
    // No ASSERT inside the loop: the preparer thread must be joined.
    EXPECT_TRUE(whole.process(frames.images[k], frames.t_s[k], &a, &wa));
    EXPECT_TRUE(halves.process(std::move(prepared[k]), frames.t_s[k], &b, &wb));
    EXPECT_EQ(wa, wb);
    EXPECT_EQ(a.features.size(), b.features.size()) << "frame " << k;
    if (a.features.size() != b.features.size()) break;
    for (std::size_t i = 0; i < a.features.size(); ++i) {
      EXPECT_EQ(a.features[i].id, b.features[i].id);
      EXPECT_EQ(a.features[i].px, b.features[i].px);
      EXPECT_EQ(a.features[i].uv_norm, b.features[i].uv_norm);
      EXPECT_EQ(a.features[i].track_length, b.features[i].track_length);
      ++compared;
    }
  }
  preparer.join();
  std::printf("[measured] %zu observations over %zu frames, identical\n", compared, frames.images.size());
  EXPECT_GT(compared, 3000u);
  // An image refused in prepare() is refused by process(), with the reason.
  PreparedImage bad;
  halves.prepare(cv::Mat(240, 376, CV_8UC1, cv::Scalar(100)), &bad);
  EXPECT_FALSE(bad.accepted);
  FeatureFrame out;
  std::string w;
  EXPECT_FALSE(halves.process(std::move(bad), frames.t_s.back() + 1.0, &out, &w));
  EXPECT_NE(w.find("calibration"), std::string::npos) << w;
}

TEST(Frontend, GyroSeededTrackingOfARotatingCamera) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  for (double deg : {2.0, 5.0}) {
    const SpinResult g = runSpin(true, deg, 8);
    const SpinResult n = runSpin(false, deg, 8);
    std::printf("[measured] camera turning %.0f deg/frame: gyro-seeded survival %.1f%% (position error median %.3f px, "
                "p95 %.3f px), unseeded survival %.1f%% (median %.3f, p95 %.3f px)\n",
                deg, 100 * g.survival, test::percentile(g.errors_px, 0.5), test::percentile(g.errors_px, 0.95),
                100 * n.survival, test::percentile(n.errors_px, 0.5), test::percentile(n.errors_px, 0.95));
    std::printf("[measured]   rejections over 8 frames: seeded KLT-lost %d / RANSAC %d / ORB gate %d; unseeded %d / %d / "
                "%d\n", g.lost_klt, g.ransac_rejected, g.gate_rejected, n.lost_klt, n.ransac_rejected, n.gate_rejected);
    // At 5 deg/frame features at the leading edge leave the view (about 40 px per frame).
    EXPECT_GT(g.survival, deg < 3.0 ? 0.85 : 0.7);
    EXPECT_LT(test::percentile(g.errors_px, 0.5), 0.2);
    EXPECT_LT(test::percentile(g.errors_px, 0.95), 1.0);
    if (deg >= 5.0) {
      EXPECT_LT(n.survival, g.survival - 0.2);
    }
  }
}

// A view sliding sideways at a constant 6.6 px per frame, the gyro reading no rotation: the seed
// with the last unexplained flow (seed_with_last_flow) lands on the feature from the second
// tracked frame on, so KLT serves nearly every point at full resolution (klt/forward_basin_px);
// the rotation-only seed is 6.6 px off every time and every point needs the whole pyramid.
TEST(Frontend, LastFlowSeedsATranslatingView) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames(1);
  const cv::Mat& base = frames.images.at(0);
  const cv::Point2f v(6.3f, -2.1f);  // px per frame
  const int nframes = 10;
  for (bool flow_seed : {true, false}) {
    Fixture f;
    FrontendOptions opt;
    opt.seed_with_last_flow = flow_seed;
    Frontend fe(f.cam, f.calib.extrinsics, opt);
    const double t0 = 100.0, dt = 0.05;
    for (int i = 0; i <= nframes * 10; ++i) {
      ImuSample s;
      s.t_s = t0 + i * 0.005;
      s.gyro_rad_s = Vec3::Zero();
      s.accel_m_s2 = Vec3(0, 0, 9.81);
      fe.addImu(s);
    }
    std::map<std::uint64_t, std::pair<int, cv::Point2f>> first;  // id -> (frame, px)
    std::vector<double> errors;
    int points = 0, full_pyramid = 0;
    for (int k = 0; k < nframes; ++k) {
      cv::Mat img;
      const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, k * v.x, 0, 1, k * v.y);
      cv::warpAffine(base, img, shift, base.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
      FeatureFrame out;
      std::string warning;
      ASSERT_TRUE(fe.process(img, t0 + k * dt, &out, &warning)) << warning;
      if (k >= 2) {
        points += fe.kltStats().points;
        full_pyramid += fe.kltStats().forward_full_pyramid;
      }
      for (const auto& o : out.features) {
        const cv::Point2f px(o.px.x(), o.px.y());
        const auto it = first.find(o.id);
        if (it == first.end()) {
          first[o.id] = {k, px};
          continue;
        }
        const cv::Point2f truth = it->second.second + static_cast<float>(k - it->second.first) * v;
        errors.push_back(std::hypot(truth.x - px.x, truth.y - px.y));
      }
    }
    std::printf("[measured] view sliding 6.6 px/frame, %s: %d of %d points tracked forward through the whole "
                "pyramid (frames 2-9), position error median %.3f px, p95 %.3f px over %zu observations\n",
                flow_seed ? "seeded with the last flow" : "rotation-only seed", full_pyramid, points,
                test::percentile(errors, 0.5), test::percentile(errors, 0.95), errors.size());
    ASSERT_GT(points, 500);
    EXPECT_LT(test::percentile(errors, 0.5), 0.1);
    EXPECT_LT(test::percentile(errors, 0.95), 0.5);
    if (flow_seed)
      EXPECT_LT(full_pyramid, points / 5);
    else
      EXPECT_EQ(full_pyramid, points);
  }
}

TEST(Frontend, BadInputWarnsAndNeverCrashes) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  Fixture f;
  const test::EurocFrames frames = test::loadEurocFrames(3);
  ASSERT_EQ(frames.images.size(), 3u);
  Frontend fe(f.cam, f.calib.extrinsics, FrontendOptions());
  FeatureFrame out;
  std::string w;
  const double t = 10.0;

  EXPECT_FALSE(fe.process(cv::Mat(), t, &out, &w));
  EXPECT_NE(w.find("empty"), std::string::npos) << w;
  EXPECT_FALSE(fe.process(cv::Mat(480, 752, CV_16UC1, cv::Scalar(1000)), t, &out, &w));
  EXPECT_NE(w.find("type"), std::string::npos) << w;
  EXPECT_FALSE(fe.process(cv::Mat(240, 376, CV_8UC1, cv::Scalar(100)), t, &out, &w));
  EXPECT_NE(w.find("calibration"), std::string::npos) << w;
  EXPECT_FALSE(fe.process(frames.images[0], NAN, &out, &w));
  EXPECT_NE(w.find("finite"), std::string::npos) << w;

  ASSERT_TRUE(fe.process(frames.images[0], t, &out, &w));
  EXPECT_TRUE(w.empty()) << w;
  ASSERT_GT(out.features.size(), 100u);
  std::uint64_t max_id = 0;
  for (const auto& o : out.features) max_id = std::max(max_id, o.id);

  EXPECT_FALSE(fe.process(frames.images[1], t, &out, &w));  // same time
  EXPECT_NE(w.find("not newer"), std::string::npos) << w;
  EXPECT_FALSE(fe.process(frames.images[1], t - 1.0, &out, &w));  // older
  EXPECT_NE(w.find("not newer"), std::string::npos) << w;

  // Colour input is converted, tracking continues.
  cv::Mat bgr;
  cv::cvtColor(frames.images[1], bgr, cv::COLOR_GRAY2BGR);
  ASSERT_TRUE(fe.process(bgr, t + 0.05, &out, &w));
  EXPECT_NE(w.find("colour"), std::string::npos) << w;
  EXPECT_GT(out.num_tracked, 100);

  // Black, then saturated frames: no features, tracks reset, with a warning.
  ASSERT_TRUE(fe.process(cv::Mat(480, 752, CV_8UC1, cv::Scalar(0)), t + 0.10, &out, &w));
  EXPECT_NE(w.find("unusable"), std::string::npos) << w;
  EXPECT_TRUE(out.features.empty());
  ASSERT_TRUE(fe.process(cv::Mat(480, 752, CV_8UC1, cv::Scalar(255)), t + 0.15, &out, &w));
  EXPECT_NE(w.find("unusable"), std::string::npos) << w;
  EXPECT_TRUE(out.features.empty());
  ASSERT_TRUE(fe.process(frames.images[2], t + 0.20, &out, &w));
  ASSERT_FALSE(out.features.empty());
  for (const auto& o : out.features) {
    EXPECT_GT(o.id, max_id);  // fresh ids, never reused
    EXPECT_EQ(o.track_length, 1);
  }
  for (const auto& o : out.features) max_id = std::max(max_id, o.id);

  // A huge gyro rotation between two frames: tracks reset.
  for (int i = 0; i <= 20; ++i) {
    ImuSample s;
    s.t_s = t + 0.20 + i * 0.005;
    s.gyro_rad_s = Vec3(0.0, 0.0, 10.0);  // 10 rad/s for 50 ms: 29 deg
    fe.addImu(s);
  }
  ImuSample bad;
  bad.t_s = t + 0.3;
  bad.gyro_rad_s = Vec3(NAN, 0, 0);
  fe.addImu(bad);
  EXPECT_EQ(fe.imuRejected(), 1u);
  ASSERT_TRUE(fe.process(frames.images[0], t + 0.25, &out, &w));
  EXPECT_NE(w.find("exceeds"), std::string::npos) << w;
  EXPECT_EQ(out.num_tracked, 0);
  for (const auto& o : out.features) EXPECT_GT(o.id, max_id);

  // A long gap: tracks reset.
  ASSERT_TRUE(fe.process(frames.images[1], t + 5.0, &out, &w));
  EXPECT_NE(w.find("gap"), std::string::npos) << w;
  EXPECT_EQ(out.num_tracked, 0);

  // Debug image: BGR, same size, something drawn.
  const cv::Mat dbg = drawFrontendDebug(frames.images[1], fe.debug());
  ASSERT_EQ(dbg.type(), CV_8UC3);
  EXPECT_EQ(dbg.size(), frames.images[1].size());
  cv::Mat gray3;
  cv::cvtColor(frames.images[1], gray3, cv::COLOR_GRAY2BGR);
  EXPECT_GT(cv::norm(dbg, gray3, cv::NORM_L1), 0.0);
  std::printf("[measured] bad-input sequence handled; last warning: %s\n", w.c_str());
}

TEST(Frontend, OptionsValidateNamesTheParameter) {
  FrontendOptions o;
  EXPECT_EQ(o.validate(), "");
  o.klt.window_px = 4;
  EXPECT_NE(o.validate().find("klt/window_px must be odd and >= 5, got 4"), std::string::npos);
  o = FrontendOptions();
  o.detector.grid_rows = 0;
  EXPECT_NE(o.validate().find("detector/grid_rows must be >= 1, got 0"), std::string::npos);
  o = FrontendOptions();
  o.max_rotation_rad = -1;
  EXPECT_NE(o.validate().find("max_rotation_rad"), std::string::npos);
  o = FrontendOptions();
  o.orb_gate.matched_sigma = 0;
  EXPECT_NE(o.validate().find("orb_gate/matched_sigma must be > 0"), std::string::npos);
  o = FrontendOptions();
  o.print(std::cout);
}

TEST(Frontend, EqualizationOptionsTrackADarkSequence) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  // A dark (x0.25) copy of the real frames: CLAHE and histogram equalization both keep tracking.
  Fixture f;
  const test::EurocFrames frames = test::loadEurocFrames(10);
  ASSERT_EQ(frames.images.size(), 10u);
  for (auto eq : {FrontendOptions::Equalization::kNone, FrontendOptions::Equalization::kHistogram,
                  FrontendOptions::Equalization::kClahe}) {
    FrontendOptions opt;
    opt.equalization = eq;
    Frontend fe(f.cam, f.calib.extrinsics, opt);
    int tracked = 0, total = 0;
    for (std::size_t k = 0; k < frames.images.size(); ++k) {
      cv::Mat dark;
      frames.images[k].convertTo(dark, CV_8UC1, 0.25);
      FeatureFrame out;
      std::string w;
      ASSERT_TRUE(fe.process(dark, frames.t_s[k], &out, &w)) << w;
      if (k > 0) {
        tracked += out.num_tracked;
        total += static_cast<int>(out.features.size());
      }
    }
    std::printf("[measured] dark sequence, equalization %d: %d of %d observations tracked\n", static_cast<int>(eq),
                tracked, total);
    EXPECT_GT(tracked, total * 9 / 10);
  }
}
