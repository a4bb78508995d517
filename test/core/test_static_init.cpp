// Static initialization (Algorithm 1) on simulated data with a known attitude and on the real
// EuRoC V1_01 start (rotor vibration), fed with synthetic still FeatureFrames.
#include <algorithm>
#include <cmath>
#include <vector>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/init/static_init.h"
#include "support/shared_data.h"

using namespace mono_msckf;

namespace {
FeatureFrame stillFrame(double t, int n, double disp_px, std::mt19937& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  FeatureFrame f;
  f.t_s = t;
  for (int i = 0; i < n; ++i) {
    FeatureObservation o;
    o.id = i + 1;
    o.px = Eigen::Vector2f(static_cast<float>(20 + 7 * i % 700 + disp_px * U(rng)), static_cast<float>(20 + 3 * i % 440));
    o.uv_norm = Eigen::Vector2d((o.px.x() - 376) / 460.0, (o.px.y() - 240) / 460.0);
    f.features.push_back(o);
  }
  f.num_tracked = n;
  f.max_displacement_px = disp_px;
  return f;
}

double deg(double r) { return r * 180.0 / M_PI; }

// Roll and pitch of a body-to-world rotation (Z-Y-X), yaw discarded.
Vec3 rollPitch(const Quaternion& q) {
  const Mat3 R = q.toRotationMatrix();
  return Vec3(std::atan2(R(2, 1), R(2, 2)), -std::asin(R(2, 0)), 0.0);
}
}  // namespace

TEST(StaticInit, SimulatedKnownAttitude) {
  std::mt19937 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  double worst = 0.0, worst_tilt = 0.0;
  for (int trial = 0; trial < 10; ++trial) {
    // Rotor vibration: periodic (blade-pass frequencies), 0.5 m/s^2 rms per axis, random phases.
    const Vec3 vib_hz(61.3, 73.9, 87.1);
    const Vec3 vib_phase(N(rng), N(rng), N(rng));
    // True attitude: roll/pitch up to ~20 deg, any yaw; biases; ADIS noise plus 0.5 m/s^2 vibration.
    const Quaternion q_true = Quaternion::exp(Vec3(0.2 * N(rng), 0.2 * N(rng), 3.0 * N(rng)));
    const Vec3 bg(0.003 * N(rng), 0.003 * N(rng), 0.003 * N(rng));
    // No accelerometer bias: while still it is indistinguishable from tilt (0.1 m/s^2 = 0.6 deg),
    // which is why the filter starts with init_roll_pitch_std_rad and init_ba_std_m_s2.
    const Vec3 ba = Vec3::Zero();
    EstimatorOptions eo;
    Estimator est(eo);
    const Vec3 f_b = q_true.conjugate().rotate(Vec3(0, 0, 9.81));
    std::string w;
    bool done = false;
    EstimatorOutput out;
    for (int k = 0; k < 200 * 4 && !done; ++k) {
      ImuSample s;
      s.t_s = 10.0 + k * 0.005;
      s.gyro_rad_s = bg + Vec3(N(rng), N(rng), N(rng)) * (1.7e-4 / std::sqrt(0.005));
      for (int a = 0; a < 3; ++a) s.gyro_rad_s(a) += 0.02 * std::sin(2 * M_PI * vib_hz(2 - a) * s.t_s + vib_phase(a));
      s.accel_m_s2 = f_b + ba + Vec3(N(rng), N(rng), N(rng)) * (2.0e-3 / std::sqrt(0.005));
      for (int a = 0; a < 3; ++a) s.accel_m_s2(a) += 0.5 * std::sqrt(2.0) * std::sin(2 * M_PI * vib_hz(a) * s.t_s + vib_phase(a));
      est.addImu(s, &w);
      if (k % 10 == 5) {
        est.addFeatures(stillFrame(s.t_s - 0.001, 60, 0.1, rng), &out, &w);
        done = est.initialized();
      }
    }
    ASSERT_TRUE(done);
    const Vec3 rp_err = rollPitch(out.state.q_w_b) - rollPitch(q_true);
    const Vec3 z_est = out.state.q_w_b.conjugate().rotate(Vec3::UnitZ()), z_true = q_true.conjugate().rotate(Vec3::UnitZ());
    worst_tilt = std::max(worst_tilt, deg(std::acos(std::min(1.0, z_est.dot(z_true)))));
    // Accelerometer bias shows up as tilt: that part is expected (not observable while still).
    worst = std::max(worst, std::max(std::fabs(deg(rp_err.x())), std::fabs(deg(rp_err.y()))));
    EXPECT_LT(std::fabs(deg(rp_err.x())), 0.3);
    EXPECT_LT(std::fabs(deg(rp_err.y())), 0.3);
    EXPECT_LT((out.state.bg_rad_s - bg).cwiseAbs().maxCoeff(), 0.003);
    EXPECT_TRUE(out.state.v_b_in_w.isZero());
    EXPECT_TRUE(out.state.p_b_in_w.isZero());
  }
  std::printf("[static init sim] 10 attitudes, 0.5 m/s^2 rms periodic rotor vibration + ADIS noise: worst roll/pitch "
              "error %.3f deg, worst tilt %.3f deg\n", worst, worst_tilt);
}

TEST(StaticInit, RealEurocStartWithRotorVibration) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const std::string path = test::sharedDataDir() + "/euroc/V1_01_easy_first5s/mav0/imu0/data.csv";
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << path;
  std::vector<ImuSample> imu;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string tok;
    double v[7];
    for (int i = 0; i < 7 && std::getline(ss, tok, ','); ++i) v[i] = std::stod(tok);
    ImuSample s;
    s.t_s = v[0] * 1e-9;
    s.gyro_rad_s = Vec3(v[1], v[2], v[3]);
    s.accel_m_s2 = Vec3(v[4], v[5], v[6]);
    imu.push_back(s);
  }
  ASSERT_GT(imu.size(), 20000u);
  EstimatorOptions eo;
  Estimator est(eo);
  std::mt19937 rng(2);
  std::string w;
  EstimatorOutput out;
  const double t0 = imu.front().t_s;
  double t_init = -1.0;
  std::size_t i = 0;
  // Frames at 20 Hz over the still 4.7 s; the whole 145 s IMU stream is fed in time order.
  for (double tf = t0 + 0.05; tf < t0 + 4.6 && t_init < 0.0; tf += 0.05) {
    while (i < imu.size() && imu[i].t_s <= tf + 0.003) est.addImu(imu[i++], &w);
    est.addFeatures(stillFrame(tf, 100, 0.1, rng), &out, &w);
    if (est.initialized()) t_init = tf - t0;
  }
  for (; i < imu.size(); ++i) est.addImu(imu[i], &w);  // the rest of the stream keeps the buffer bounded
  ASSERT_GT(t_init, 0.0);
  const Vec3 bg_ref(-0.0022, 0.0207, 0.0758);
  // Gravity direction in the initialized world frame: the mean specific force, rotated to the
  // world, must point along +z (gravity along -z).
  Vec3 mean_acc = Vec3::Zero();
  int n = 0;
  for (const auto& s : imu)
    if (s.t_s > t0 && s.t_s < t0 + t_init) {
      mean_acc += s.accel_m_s2;
      ++n;
    }
  mean_acc /= n;
  const Vec3 f_w = out.state.q_w_b.rotate(mean_acc).normalized();
  const double g_angle_deg = deg(std::acos(std::min(1.0, f_w.z())));
  std::printf("[static init euroc] initialized %.2f s after the start: gyro bias %.4f %.4f %.4f rad/s (ref -0.0022 "
              "0.0207 0.0758), gravity off -z by %.3f deg; %s\n",
              t_init, out.state.bg_rad_s.x(), out.state.bg_rad_s.y(), out.state.bg_rad_s.z(), g_angle_deg,
              out.health_message.c_str());
  EXPECT_LT(t_init, 2.0);
  EXPECT_LT((out.state.bg_rad_s - bg_ref).cwiseAbs().maxCoeff(), 0.004);
  EXPECT_LT(g_angle_deg, 0.5);
}

TEST(StaticInit, MovingOrFeaturelessOrNoImuDoesNotInitialize) {
  std::mt19937 rng(3);
  EstimatorOptions eo;
  std::string w;
  EstimatorOutput out;
  {  // Moving scene.
    Estimator est(eo);
    for (int k = 0; k < 800; ++k) {
      ImuSample s;
      s.t_s = k * 0.005;
      s.accel_m_s2 = Vec3(0, 0, 9.81);
      est.addImu(s, &w);
      if (k % 10 == 5) est.addFeatures(stillFrame(s.t_s, 60, 5.0, rng), &out, &w);
    }
    EXPECT_FALSE(est.initialized());
    EXPECT_EQ(out.health, Health::kNotInitialized);
  }
  {  // Too few features to judge.
    Estimator est(eo);
    for (int k = 0; k < 800; ++k) {
      ImuSample s;
      s.t_s = k * 0.005;
      s.accel_m_s2 = Vec3(0, 0, 9.81);
      est.addImu(s, &w);
      if (k % 10 == 5) est.addFeatures(stillFrame(s.t_s, 5, 0.1, rng), &out, &w);
    }
    EXPECT_FALSE(est.initialized());
  }
  {  // IMU missing over the still interval (a 0.5 s hole).
    StaticInitializer init(eo.static_init, eo.propagator.gravity_in_w);
    ImuBuffer buf;
    for (int k = 0; k < 400; ++k) {
      if (k > 100 && k < 200) continue;
      ImuSample s;
      s.t_s = k * 0.005;
      s.accel_m_s2 = Vec3(0, 0, 9.81);
      buf.push(s);
    }
    for (int f = 0; f < 30; ++f) init.addFrame(stillFrame(0.1 + f * 0.05, 60, 0.1, rng));
    ASSERT_TRUE(init.stillLongEnough());
    StaticInitResult r;
    std::string why;
    EXPECT_FALSE(init.initialize(buf, 0.1 + 29 * 0.05, &r, &why));
    EXPECT_NE(why.find("gap"), std::string::npos) << why;
  }
  {  // Waiting message is throttled: at most one per waiting_log_period_s.
    Estimator est(eo);
    int messages = 0;
    for (int k = 0; k < 2000; ++k) {
      ImuSample s;
      s.t_s = k * 0.005;
      s.accel_m_s2 = Vec3(0, 0, 9.81);
      est.addImu(s, &w);
      if (k % 10 == 5) {
        std::string fw;
        est.addFeatures(stillFrame(s.t_s, 60, 5.0, rng), &out, &fw);
        if (fw.find("waiting") != std::string::npos) ++messages;
      }
    }
    EXPECT_LE(messages, 6);  // 10 s of frames, one message per 2 s
    EXPECT_GE(messages, 4);
  }
}

TEST(StaticInit, ImuStartingLateInitializesOnceTheWindowIsCovered) {
  std::mt19937 rng(4);
  EstimatorOptions eo;
  Estimator est(eo);
  std::string w;
  EstimatorOutput out;
  double t_init = -1.0;
  for (int k = 0; k < 200 * 8 && t_init < 0.0; ++k) {
    const double t = k * 0.005;
    if (t >= 1.0) {  // the IMU driver comes up 1 s after the camera
      ImuSample s;
      s.t_s = t;
      s.accel_m_s2 = Vec3(0.3, -0.2, 9.8);
      s.gyro_rad_s = Vec3(0.001, -0.002, 0.003);
      est.addImu(s, &w);
    }
    if (k % 10 == 5) {
      est.addFeatures(stillFrame(t - 0.001, 60, 0.1, rng), &out, &w);
      if (est.initialized()) t_init = t;
    }
  }
  std::printf("[static init late imu] camera still from 0 s, IMU from 1 s: initialized at %.2f s\n", t_init);
  ASSERT_GT(t_init, 0.0);
  EXPECT_LE(t_init, 1.0 + eo.static_init.max_window_s + 0.2);
  EXPECT_GE(t_init, 1.0 + 0.05 * (eo.static_init.min_frames - 1) - 0.2);
  EXPECT_LT((out.state.bg_rad_s - Vec3(0.001, -0.002, 0.003)).norm(), 1e-9);
}

// After a reset in a still scene the first frame can come a little before the first IMU sample
// (here 2 ms: a negative camera time shift). The initializer must not wait for the scene to move:
// it uses the part the IMU covers as soon as that spans still_min_frames frames.
TEST(StaticInit, FirstFrameJustBeforeTheImuDoesNotBlockInitialization) {
  std::mt19937 rng(5);
  EstimatorOptions eo;
  Estimator est(eo);
  std::string w;
  EstimatorOutput out;
  int frames = 0, frames_at_init = -1;
  for (int k = 0; k < 200 * 6 && frames_at_init < 0; ++k) {
    const double t = 100.0 + k * 0.005;
    ImuSample s;
    s.t_s = t + 0.002;
    s.accel_m_s2 = Vec3(0.1, 0.2, 9.8);
    est.addImu(s, &w);
    if (k % 10 == 0) {
      est.addFeatures(stillFrame(t, 60, 0.1, rng), &out, &w);
      ++frames;
      if (est.initialized()) frames_at_init = frames;
    }
  }
  std::printf("[static init] first frame 2 ms before the IMU: initialized at frame %d (still_min_frames %d)\n",
              frames_at_init, eo.static_init.min_frames);
  ASSERT_GT(frames_at_init, 0) << "never initialized";
  EXPECT_LE(frames_at_init, eo.static_init.min_frames + 2);
}

// The still-scene test on a quantile of the tracks (issue 10): frames of 150 tracks with 0.05 px
// of noise, fed to the detector alone.
namespace {
struct TrackScene {
  std::vector<std::uint64_t> ids;
  std::vector<Eigen::Vector2f> px;
  std::uint64_t next_id = 1;
  explicit TrackScene(int n) {
    for (int i = 0; i < n; ++i) add(Eigen::Vector2f(20.0f + (37 * i) % 700, 20.0f + (53 * i) % 440));
  }
  void add(const Eigen::Vector2f& p) {
    ids.push_back(next_id++);
    px.push_back(p);
  }
  FeatureFrame frame(double t, std::mt19937& rng) const {
    std::normal_distribution<float> N(0.0f, 0.05f);
    FeatureFrame f;
    f.t_s = t;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      FeatureObservation o;
      o.id = ids[i];
      o.px = px[i] + Eigen::Vector2f(N(rng), N(rng));
      f.features.push_back(o);
    }
    f.num_tracked = static_cast<int>(ids.size());
    f.max_displacement_px = 0.1;
    return f;
  }
};
}  // namespace

TEST(StillScene, AFewJumpingTracksDoNotRestartTheInterval) {
  // Gain jitter: every frame 3 of 150 tracks jump by 2.5 px (the single largest displacement, the
  // old test, restarted the interval every frame; 3 is 2 % of the tracks).
  EstimatorOptions eo;
  StaticInitializer det(eo.static_init, eo.propagator.gravity_in_w);
  TrackScene scene(150);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> pick(0, 149);
  int restarts = 0;
  for (int k = 0; k < eo.static_init.min_frames; ++k) {
    FeatureFrame f = scene.frame(k * 0.05, rng);
    for (int j = 0; j < 3; ++j) f.features[pick(rng)].px += Eigen::Vector2f(2.5f, 0.0f);
    f.max_displacement_px = 2.5;
    if (det.addFrame(f) != StillStatus::kStill) ++restarts;
  }
  EXPECT_EQ(restarts, 0);
  EXPECT_TRUE(det.stillLongEnough()) << det.stillFrames() << " still frames";
}

TEST(StillScene, ReplacedTracksDoNotRestartTheInterval) {
  // An exposure step loses 90 % of the tracks; the front-end detects new ones: measured from their
  // own first frame, the new tracks keep the interval going.
  EstimatorOptions eo;
  StaticInitializer det(eo.static_init, eo.propagator.gravity_in_w);
  TrackScene scene(150);
  std::mt19937 rng(4);
  for (int k = 0; k < eo.static_init.min_frames; ++k) {
    if (k == eo.static_init.min_frames / 2) {
      TrackScene replaced(0);
      replaced.next_id = 1000;
      for (std::size_t i = 0; i < scene.ids.size(); ++i) {
        if (i % 10 == 0) {
          replaced.ids.push_back(scene.ids[i]);
          replaced.px.push_back(scene.px[i]);
        } else {
          replaced.add(scene.px[i] + Eigen::Vector2f(3.0f, 1.0f));
        }
      }
      scene = replaced;
    }
    const StillStatus st = det.addFrame(scene.frame(k * 0.05, rng));
    // The frame of the step cannot be judged (15 tracks continued): held, not counted.
    if (k == eo.static_init.min_frames / 2) EXPECT_EQ(st, StillStatus::kTooFewFeatures);
    else EXPECT_EQ(st, StillStatus::kStill) << "frame " << k;
  }
  EXPECT_EQ(det.stillFrames(), eo.static_init.min_frames - 1);
  EXPECT_TRUE(det.addFrame(scene.frame(eo.static_init.min_frames * 0.05, rng)) == StillStatus::kStill &&
              det.stillLongEnough());
}

TEST(StillScene, MotionOfMostTracksIsMotion) {
  EstimatorOptions eo;
  // Frame-to-frame motion of 1.2 px on every track: moving at the second frame.
  {
    StaticInitializer det(eo.static_init, eo.propagator.gravity_in_w);
    TrackScene scene(150);
    std::mt19937 rng(5);
    EXPECT_EQ(det.addFrame(scene.frame(0.0, rng)), StillStatus::kStill);
    for (auto& p : scene.px) p += Eigen::Vector2f(1.2f, 0.0f);
    EXPECT_EQ(det.addFrame(scene.frame(0.05, rng)), StillStatus::kMoving);
  }
  // A slow drift (0.3 px per frame, below the per-frame threshold) is caught by the motion since
  // the first still frame within 2 * 0.8 / 0.3 ~ 6 frames, and never reaches still_min_frames.
  {
    StaticInitializer det(eo.static_init, eo.propagator.gravity_in_w);
    TrackScene scene(150);
    std::mt19937 rng(6);
    int longest = 0;
    for (int k = 0; k < 3 * eo.static_init.min_frames; ++k) {
      for (auto& p : scene.px) p += Eigen::Vector2f(0.3f, 0.0f);
      det.addFrame(scene.frame(k * 0.05, rng));
      longest = std::max(longest, det.stillFrames());
    }
    EXPECT_LE(longest, 7);
    EXPECT_FALSE(det.stillLongEnough());
  }
  // A few tracks moving (a person walking through a corner of the view) is not the camera moving:
  // with 15 % of 150 tracks moving 2 px per frame the 0.8 quantile stays on the static ones.
  {
    StaticInitializer det(eo.static_init, eo.propagator.gravity_in_w);
    TrackScene scene(150);
    std::mt19937 rng(7);
    int moving = 0;
    for (int k = 0; k < eo.static_init.min_frames; ++k) {
      for (std::size_t i = 0; i < scene.px.size() * 15 / 100; ++i) scene.px[i] += Eigen::Vector2f(2.0f, 0.0f);
      if (det.addFrame(scene.frame(k * 0.05, rng)) != StillStatus::kStill) ++moving;
    }
    EXPECT_EQ(moving, 0);
  }
}
