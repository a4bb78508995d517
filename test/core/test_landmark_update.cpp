// SLAM features (filter/landmark_update.h): the landmark block's insertion and removal, the
// observation Jacobian against numerical differentiation, the delayed initialization against a
// joint update from an uninformative prior, and the estimator with and without SLAM features on
// the feature-level simulation.
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/landmark_update.h"
#include "mono_msckf/core/filter/measurement.h"
#include "mono_msckf/core/filter/update.h"
#include "support/camera_fixtures.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {
constexpr double kSigma2 = 1.0 / (460.0 * 460.0);

// Clones moving along x and looking along +z (identity extrinsic rotation), a random SPD covariance.
FilterState windowState(std::mt19937& rng, int clones, bool calibration) {
  std::normal_distribution<double> N(0.0, 1.0);
  FilterState s;
  s.estimate_extrinsics = calibration;
  s.estimate_intrinsics = calibration;
  s.estimate_time_offset = calibration;
  s.camera = eurocCam0Model();
  s.extrinsics.p_c_in_b = Vec3(0.05, 0.01, -0.02);
  s.extrinsics.q_b_c = Quaternion::exp(Vec3(0.01, -0.02, 0.015));
  for (int k = 0; k < clones; ++k) {
    Clone c;
    c.id = k;
    c.p_b_in_w = Vec3(0.08 * k, 0.01 * N(rng), 0.01 * N(rng));
    c.q_w_b = Quaternion::exp(0.03 * Vec3(N(rng), N(rng), N(rng)));
    c.q_w_b_fej = c.q_w_b;
    c.p_b_in_w_fej = c.p_b_in_w;
    s.clones.push_back(c);
  }
  const int n = s.dim();
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n) * 0.01;
  s.P = A * A.transpose() + Eigen::MatrixXd::Identity(n, n) * 1e-4;
  return s;
}

Eigen::MatrixXd randomSpd(int n, double scale) {
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n) * scale;
  return A * A.transpose() + Eigen::MatrixXd::Identity(n, n) * scale * scale;
}
}  // namespace

TEST(LandmarkState, InsertGoesBeforeTheClonesAndRemoveRestoresTheCovariance) {
  std::mt19937 rng(3);
  FilterState s = windowState(rng, 5, true);
  Landmark first;
  first.id = 7;
  insertLandmark(first, Eigen::MatrixXd::Random(3, s.dim()) * 1e-3, Mat3::Identity() * 0.01, &s);
  const FilterState before = s;
  const int n = s.dim();
  const int at = s.cloneStart();
  const Eigen::MatrixXd P_lx = Eigen::MatrixXd::Random(3, n) * 1e-3;
  const Mat3 P_ll = randomSpd(3, 0.1);
  Landmark l;
  l.id = 42;
  insertLandmark(l, P_lx, P_ll, &s);
  ASSERT_EQ(s.dim(), n + 3);
  ASSERT_EQ(s.landmarkIndex(1), at);
  EXPECT_EQ(s.cloneStart(), at + 3);
  EXPECT_EQ(s.findLandmark(42), 1);
  EXPECT_EQ(s.findLandmark(5), -1);
  // The landmark's rows hold P_lx (the clone columns moved right), the rest is untouched.
  EXPECT_EQ(s.P.block(at, 0, 3, at), P_lx.leftCols(at));
  EXPECT_EQ(s.P.block(at, at + 3, 3, n - at), P_lx.rightCols(n - at));
  EXPECT_EQ(s.P.block(0, at, at, 3), P_lx.leftCols(at).transpose());
  EXPECT_TRUE((s.P.block<3, 3>(at, at).isApprox(P_ll)));
  EXPECT_EQ(s.P.bottomRightCorner(n - at, n - at), before.P.bottomRightCorner(n - at, n - at));
  EXPECT_EQ(s.P.topLeftCorner(at, at), before.P.topLeftCorner(at, at));
  removeLandmark(1, &s);
  ASSERT_EQ(s.dim(), n);
  EXPECT_EQ(s.P, before.P);
  // Removing the first of several moves the next one into its columns.
  insertLandmark(l, P_lx, P_ll, &s);
  removeLandmark(0, &s);
  ASSERT_EQ(s.landmarks.size(), 1u);
  EXPECT_EQ(s.landmarks[0].id, 42u);
  EXPECT_TRUE((s.P.block<3, 3>(s.landmarkIndex(0), s.landmarkIndex(0)).isApprox(P_ll)));
  // Several at once (one copy) equal one at a time.
  for (std::uint64_t id : {50u, 51u, 52u}) {
    l.id = id;
    insertLandmark(l, Eigen::MatrixXd::Random(3, s.dim()) * 1e-3, randomSpd(3, 0.1), &s);
  }
  FilterState one_by_one = s;
  removeLandmark(3, &one_by_one);
  removeLandmark(1, &one_by_one);
  removeLandmark(0, &one_by_one);
  removeLandmarks({1, 3, 0}, &s);
  ASSERT_EQ(s.landmarks.size(), 1u);
  EXPECT_EQ(s.landmarks[0].id, 51u);
  EXPECT_EQ(s.P, one_by_one.P);
  EXPECT_EQ(s.dim(), one_by_one.dim());
}

// H of a landmark observation against central differences of its residual, over every column it
// names: extrinsics, intrinsics (the raw pixel re-undistorted under the perturbed calibration),
// the clone and the landmark; at an exact observation (r = 0), where the whitening's own
// derivative drops out.
TEST(LandmarkObservation, JacobianMatchesNumericalDifferentiation) {
  std::mt19937 rng(5);
  FilterState s = windowState(rng, 4, true);
  Landmark l;
  l.id = 1;
  l.p_in_w = Vec3(0.4, -0.3, 4.0);
  l.p_in_w_fej = l.p_in_w;
  insertLandmark(l, Eigen::MatrixXd::Zero(3, s.dim()), Mat3::Identity() * 0.01, &s);
  const int k_clone = 2;
  Eigen::Vector2d uv;
  ASSERT_TRUE(project(s.clones[k_clone], s.extrinsics, l.p_in_w, &uv));
  const Eigen::Vector2d px = s.camera.distort(uv);
  auto residual = [&](const FilterState& x, Eigen::Vector2d* r) {
    Eigen::Vector2d z;
    if (!x.camera.undistort(px, &z)) return false;
    ProjectedFeature f;
    if (!buildLandmarkObservation(x, 0, k_clone, z, &f)) return false;
    *r = f.r;
    return true;
  };
  ProjectedFeature f;
  ASSERT_TRUE(buildLandmarkObservation(s, 0, k_clone, uv, &f));
  ASSERT_EQ(f.blocks.size(), 4u);  // extrinsics, intrinsics, clone, landmark
  EXPECT_LT(f.r.norm(), 1e-12);
  double worst = 0.0;
  for (int b = 0, col = 0; b < 4; col += f.blocks[b].width, ++b) {
    for (int j = 0; j < f.blocks[b].width; ++j) {
      const int i = f.blocks[b].index + j;
      const bool intrinsic = i >= s.intrinsicIndex() && i < s.intrinsicIndex() + s.intrinsicDim();
      const double h = intrinsic ? parameterStep(i - s.intrinsicIndex()) : 1e-6;
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(s.dim());
      FilterState plus = s, minus = s;
      dx(i) = h;
      injectErrorState(dx, &plus);
      injectErrorState(-dx, &minus);
      Eigen::Vector2d rp, rm;
      ASSERT_TRUE(residual(plus, &rp) && residual(minus, &rm));
      const Eigen::Vector2d numeric = -(rp - rm) / (2.0 * h);  // r(x + dx) = r(x) - H dx
      const double err = (numeric - f.H.col(col + j)).norm() / std::max(1e-3, f.H.col(col + j).norm());
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-6) << "state column " << i;
    }
  }
  std::printf("landmark observation Jacobian: worst relative error %.2e over %d columns\n", worst,
              static_cast<int>(f.H.cols()));
  // FEJ at the first estimates equal to the current ones gives the same rows.
  s.use_fej = true;
  ProjectedFeature g;
  ASSERT_TRUE(buildLandmarkObservation(s, 0, k_clone, uv, &g));
  EXPECT_TRUE(g.H.isApprox(f.H, 1e-12));
}

// Initializing a landmark from the three rows outside H_f's left nullspace and updating with the
// rest is the joint EKF update of the state augmented with the point under an uninformative prior.
TEST(LandmarkInitialization, EqualsAJointUpdateFromAnUninformativePrior) {
  std::mt19937 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  FilterState s = windowState(rng, 6, false);
  s.camera = CameraModel();  // no lens: unwhitened rows, the plain normalized model
  const Vec3 p_true(0.3, -0.2, 3.5);
  std::vector<int> idx;
  std::vector<Eigen::Vector2d> uv;
  for (int k = 0; k < 6; ++k) {
    Eigen::Vector2d z;
    ASSERT_TRUE(project(s.clones[k], s.extrinsics, p_true, &z));
    idx.push_back(k);
    uv.push_back(z + std::sqrt(kSigma2) * Eigen::Vector2d(N(rng), N(rng)));
  }
  const Vec3 p_hat = p_true + Vec3(0.01, -0.02, 0.05);  // the triangulation's point

  // Delayed initialization, then the nullspace rows.
  FilterState a = s;
  ProjectedFeature pf;
  LandmarkInit init;
  ASSERT_TRUE(buildProjectedFeature(a, idx, uv, p_hat, &pf, &init));
  const int at = a.cloneStart();
  FilterState too_far = a;  // a 100 % relative std bound accepts it, 0.1 % refuses it
  EXPECT_FALSE(initializeLandmark(9, p_hat, init, kSigma2, cameraPose(a.clones[5], a.extrinsics).p_c_in_w, 1e-3, &too_far));
  EXPECT_EQ(too_far.dim(), a.dim());
  ASSERT_TRUE(initializeLandmark(9, p_hat, init, kSigma2, cameraPose(a.clones[5], a.extrinsics).p_c_in_w, 1.0, &a));
  shiftColumns(at, 3, &pf.blocks);
  UpdateOptions uo;
  uo.sigma2 = kSigma2;
  ASSERT_TRUE(ekfUpdate({pf}, uo, &a, nullptr));

  // Joint: the point in the state with a huge prior, all 12 rows at once.
  FilterState b = s;
  Landmark l;
  l.id = 9;
  l.p_in_w = l.p_in_w_fej = p_hat;
  insertLandmark(l, Eigen::MatrixXd::Zero(3, b.dim()), Mat3::Identity() * 1e8, &b);
  const int c0 = kImuErrorDim;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(12, b.dim() - c0);
  Eigen::VectorXd r(12);
  for (int k = 0; k < 6; ++k) {
    ObservationJacobian J;
    ASSERT_TRUE(observe(b.clones[k], b.extrinsics, p_hat, uv[k], &J));
    H.block<2, 3>(2 * k, b.landmarkIndex(0) - c0) = J.H_feature;
    H.block<2, 6>(2 * k, b.cloneIndex(k) - c0) = J.H_clone;
    r.segment<2>(2 * k) = J.residual;
  }
  Eigen::VectorXd dx;
  ASSERT_TRUE(kalmanCorrection(H, r, c0, kSigma2, &b.P, &dx));
  injectErrorState(dx, &b);

  ASSERT_EQ(a.dim(), b.dim());
  const double p_rel = (a.P - b.P).norm() / b.P.norm();
  const double lm_diff = (a.landmarks[0].p_in_w - b.landmarks[0].p_in_w).norm();
  double clone_diff = 0.0;
  for (int k = 0; k < 6; ++k) clone_diff = std::max(clone_diff, (a.clones[k].p_b_in_w - b.clones[k].p_b_in_w).norm());
  std::printf("delayed vs joint: covariance rel. diff %.2e, landmark %.2e m, clones %.2e m; landmark error %.4f m "
              "(triangulated %.4f m), sigma %.4f m\n", p_rel, lm_diff, clone_diff,
              (a.landmarks[0].p_in_w - p_true).norm(), (p_hat - p_true).norm(),
              std::sqrt(a.P.block<3, 3>(a.landmarkIndex(0), a.landmarkIndex(0)).trace()));
  EXPECT_LT(p_rel, 1e-6);
  EXPECT_LT(lm_diff, 1e-6);
  EXPECT_LT(clone_diff, 1e-8);
  // The update moved the point toward the truth.
  EXPECT_LT((a.landmarks[0].p_in_w - p_true).norm(), 0.5 * (p_hat - p_true).norm());
}

namespace {
struct SlamRuns {
  double rms = 0.0, nees_rot = 0.0, nees_pos = 0.0, total_ms = 0.0;
  int diverged = 0;
};

// seeds x 60 s of the feature simulation; long_tracks: features stay tracked up to 400 frames
// (1 % loss per frame) instead of at most 40 (3 %), so that SLAM features outlive a track length.
// data_drift_px: the simulated tracks' slowly varying error (FeatureSimOptions::track_drift_px);
// model_drift_px: the filter's slam_point_drift_px (negative: the default).
SlamRuns runSeeds(int max_slam, int seeds, bool long_tracks, double data_drift_px = 0.0, double model_drift_px = -1.0) {
  SlamRuns m;
  for (int k = 0; k < seeds; ++k) {
    FeatureSimOptions so;
    so.duration_s = 60.0;
    so.features_per_frame = 80;
    if (long_tracks) {
      so.max_track_frames = 400;
      so.track_loss_prob = 0.01;
    }
    so.track_drift_px = data_drift_px;
    so.seed = 300 + k;
    const SimData d = simulate(so);
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.max_slam_features = max_slam;
    if (model_drift_px >= 0.0) eo.slam_point_drift_px = model_drift_px;
    const SimRunResult r = runEstimatorOnSim(d, eo, 3000 + k, true);
    std::printf("[slam %d%s] seed %d: RMS %.4f m, NEES rot %.2f pos %.2f, back-end %.2f ms%s\n", max_slam,
                long_tracks ? " long" : "", k, r.rms_pos_err_m, r.mean_nees_rot, r.mean_nees_pos, r.mean_total_ms,
                r.diverged ? " DIVERGED" : "");
    m.diverged += r.diverged;
    m.rms += r.rms_pos_err_m / seeds;
    m.nees_rot += r.mean_nees_rot / seeds;
    m.nees_pos += r.mean_nees_pos / seeds;
    m.total_ms += r.mean_total_ms / seeds;
  }
  std::printf("[slam %d%s] %d seeds x 60 s: RMS %.4f m, NEES rot %.2f pos %.2f, back-end mean %.2f ms\n", max_slam,
              long_tracks ? " long" : "", seeds, m.rms, m.nees_rot, m.nees_pos, m.total_ms);
  return m;
}

// Two-sided 95 % band of the mean of 4 runs' 3-dof NEES: chi2(12) / 4 quantiles.
constexpr double kNeesLow = 1.1, kNeesHigh = 5.8;
}  // namespace

// Long tracks: SLAM features carry a point beyond one track length. Measured (4 seeds) against the
// MSCKF-only filter: 0.79x the RMS with the default point random walk (0.1 px), 0.68x without it,
// 0.92x with 0.3 px.
TEST(EstimatorSlam, LongTracksAreMoreAccurateAsSlamFeaturesAndStayConsistent) {
  const SlamRuns off = runSeeds(0, 4, true);
  const SlamRuns on = runSeeds(40, 4, true);
  std::printf("long tracks, SLAM features 40 vs 0: RMS %.4f vs %.4f m (%.2fx)\n", on.rms, off.rms, on.rms / off.rms);
  EXPECT_EQ(off.diverged + on.diverged, 0);
  EXPECT_LT(on.rms, 0.88 * off.rms);
  EXPECT_GT(on.nees_rot, kNeesLow);
  EXPECT_LT(on.nees_rot, kNeesHigh);
  EXPECT_GT(on.nees_pos, kNeesLow);
  EXPECT_LT(on.nees_pos, kNeesHigh);
}

// Tracks of at most 40 frames: a landmark lives at most 20 frames more than an MSCKF track, so
// little changes, and nothing gets worse.
TEST(EstimatorSlam, ShortTracksNoWorseWithSlamFeatures) {
  const SlamRuns off = runSeeds(0, 4, false);
  const SlamRuns on = runSeeds(40, 4, false);
  std::printf("short tracks, SLAM features 40 vs 0: RMS %.4f vs %.4f m (%.2fx)\n", on.rms, off.rms, on.rms / off.rms);
  EXPECT_EQ(off.diverged + on.diverged, 0);
  EXPECT_LT(on.rms, 1.05 * off.rms);
}

// Track errors that vary along a track (a random walk of 0.1 px per frame, as a KLT track's subpixel
// bias changing with the view): a landmark kept for hundreds of frames passes them to the pose unless
// its point may wander as well (slam_point_drift_px). Measured (4 seeds): MSCKF only 0.0454 m, SLAM
// features 0.0468 m (NEES 4.25 / 5.43), with the random walk 0.0395 m (3.52 / 4.16).
TEST(EstimatorSlam, SlowlyVaryingTrackErrorsNeedThePointRandomWalk) {
  const SlamRuns off = runSeeds(0, 4, true, 0.1, 0.0);
  const SlamRuns raw = runSeeds(40, 4, true, 0.1, 0.0);
  const SlamRuns walk = runSeeds(40, 4, true, 0.1, 0.1);
  std::printf("track drift 0.1 px/frame: RMS MSCKF only %.4f m, SLAM %.4f m, SLAM with the point random walk %.4f m\n",
              off.rms, raw.rms, walk.rms);
  EXPECT_EQ(off.diverged + raw.diverged + walk.diverged, 0);
  EXPECT_LT(walk.rms, 0.93 * raw.rms);
  EXPECT_LT(walk.rms, 0.95 * off.rms);
  EXPECT_LT(walk.nees_pos, raw.nees_pos);
  EXPECT_LT(walk.nees_pos, kNeesHigh);
  EXPECT_LT(walk.nees_rot, kNeesHigh);
}
