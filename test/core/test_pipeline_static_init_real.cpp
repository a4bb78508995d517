// Static initialization on the real EuRoC start, end to end: the real front-end tracks the 95 real
// frames of V1_01_easy while the rotors vibrate, the estimator detects the still scene from those
// tracks alone (paper Algorithm 1) and initializes from the real IMU.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/frontend/frontend.h"
#include "support/frontend_test_data.h"
#include "support/shared_data.h"

using namespace mono_msckf;

TEST(PipelineStaticInit, RealEurocFramesAndImu) {
  MONO_MSCKF_REQUIRE_EUROC_DATA();
  const test::EurocFrames frames = test::loadEurocFrames();
  ASSERT_GT(frames.t_s.size(), 60u) << "real EuRoC frames missing under " << test::eurocMavDir();
  const std::vector<ImuSample> imu = test::loadEurocImu(frames.t_s.front() - 0.5, frames.t_s.back() + 0.1);
  ASSERT_GT(imu.size(), 500u);
  const CameraCalibration calib = test::eurocCalibration();

  Frontend frontend(calib.cameraModel(), calib.extrinsics, FrontendOptions());
  EstimatorOptions options;
  options.extrinsics = calib.extrinsics;
  Estimator estimator(options);

  size_t next_imu = 0;
  double init_time_s = -1.0;
  EstimatorOutput at_init;
  double max_drift_m = 0.0;  // position change since the initialization while the vehicle stands
  for (size_t i = 0; i < frames.t_s.size(); ++i) {
    const double t = frames.t_s[i];
    // The offline runner's order: all IMU up to the image time first.
    for (; next_imu < imu.size() && imu[next_imu].t_s <= t + 1e-9; ++next_imu) {
      std::string warning;
      frontend.addImu(imu[next_imu]);
      ASSERT_TRUE(estimator.addImu(imu[next_imu], &warning)) << warning;
    }
    FeatureFrame frame;
    std::string warning;
    ASSERT_TRUE(frontend.process(frames.images[i], t, &frame, &warning)) << warning;
    EstimatorOutput out;
    ASSERT_TRUE(estimator.addFeatures(frame, &out, &warning)) << warning;
    if (out.just_initialized) {
      init_time_s = t - frames.t_s.front();
      at_init = out;
      std::printf("[figure] %s\n", out.health_message.c_str());
    }
    if (init_time_s >= 0.0 && out.initialized && out.frame_processed)
      max_drift_m = std::max(max_drift_m, (out.state.p_b_in_w - at_init.state.p_b_in_w).norm());
  }
  ASSERT_GE(init_time_s, 0.0) << "never initialized on the real still start";
  const Vec3 bg = at_init.state.bg_rad_s;
  const Vec3 reference(-0.0022, 0.0207, 0.0758);  // EuRoC ground-truth gyro bias of V1
  // Gravity check independent of the initializer's own averaging window: the mean specific force
  // over the whole still clip, rotated by the initialized attitude, must point up (+z).
  Vec3 mean_accel = Vec3::Zero();
  for (const ImuSample& s : imu) mean_accel += s.accel_m_s2;
  mean_accel /= static_cast<double>(imu.size());
  const Vec3 up = at_init.state.q_w_b.rotate(mean_accel).normalized();
  const double gravity_err_deg = std::acos(std::min(1.0, up.z())) * 180.0 / M_PI;
  std::printf("[figure] real EuRoC: initialized %.2f s after the first frame; gyro bias (%.4f %.4f %.4f) rad/s vs "
              "ground truth (%.4f %.4f %.4f); gravity off -z by %.3f deg\n",
              init_time_s, bg.x(), bg.y(), bg.z(), reference.x(), reference.y(), reference.z(), gravity_err_deg);
  const double still_left_s = frames.t_s.back() - frames.t_s.front() - init_time_s;
  std::printf("[figure] real EuRoC: standing-still drift %.2f mm over the remaining %.2f s\n", 1e3 * max_drift_m,
              still_left_s);
  // Issue 10 targets: started within 1.0 s of the first frame, <= 3 mm of drift while standing.
  EXPECT_LE(init_time_s, 1.0);
  EXPECT_LE(max_drift_m, 3e-3);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(bg[k], reference[k], 0.004) << "axis " << k;
  EXPECT_LT(gravity_err_deg, 0.5);
  EXPECT_TRUE(at_init.state.v_b_in_w.isZero());
  EXPECT_TRUE(at_init.state.ba_m_s2.isZero());
}
