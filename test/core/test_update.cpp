// Nullspace projection + QR compression + EKF update: the compressed system (dense Householder or
// SPQR) gives the same update as the uncompressed projected one; chi-square quantiles; gating.
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/filter/chi2.h"
#include "mono_msckf/core/filter/landmark_update.h"
#include "mono_msckf/core/filter/measurement.h"
#include "mono_msckf/core/filter/update.h"
#include "support/camera_fixtures.h"

using namespace mono_msckf;

namespace {
constexpr double kSigma = 1.0 / 460.0;

// A window of clones moving along x, looking along +z, points 3-6 m ahead, observations with noise.
struct Problem {
  FilterState s;
  std::vector<ProjectedFeature> features;
};

// Copies a feature's compact H into the rows starting at `row` of a full-width H whose column 0
// is state column c0.
void scatter(const ProjectedFeature& f, int row, int c0, Eigen::MatrixXd* H) {
  int col = 0;
  for (const ColumnBlock& b : f.blocks) {
    H->block(row, b.index - c0, f.H.rows(), b.width) = f.H.block(0, col, f.H.rows(), b.width);
    col += b.width;
  }
}

Problem randomProblem(std::mt19937& rng, int clones, int n_features, bool intrinsics = false) {
  std::normal_distribution<double> N(0.0, 1.0);
  Problem pr;
  FilterState& s = pr.s;
  s.estimate_extrinsics = true;
  s.estimate_intrinsics = intrinsics;
  s.camera = test::eurocCam0Model();  // radtan: the intrinsics block is 8 wide
  s.extrinsics.p_c_in_b = Vec3(0.05, 0.0, 0.0);
  for (int k = 0; k < clones; ++k) {
    Clone c;
    c.id = k;
    c.p_b_in_w = Vec3(0.05 * k, 0.01 * N(rng), 0.01 * N(rng));
    c.q_w_b = Quaternion::exp(0.02 * Vec3(N(rng), N(rng), N(rng)));
    s.clones.push_back(c);
  }
  const int n = s.dim();
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n) * 0.01;
  s.P = A * A.transpose() + Eigen::MatrixXd::Identity(n, n) * 1e-4;
  for (int f = 0; f < n_features; ++f) {
    const Vec3 p(N(rng), N(rng), 3.0 + 3.0 * std::abs(N(rng)));
    const int len = 3 + f % (clones - 2);
    const int first = f % (clones - len + 1);
    std::vector<int> idx;
    std::vector<Eigen::Vector2d> uv;

    for (int k = first; k < first + len; ++k) {
      Eigen::Vector2d z;
      project(s.clones[k], s.extrinsics, p, &z);
      idx.push_back(k);
      uv.push_back(z + kSigma * Eigen::Vector2d(N(rng), N(rng)));

    }
    ProjectedFeature pf;
    if (buildProjectedFeature(s, idx, uv, p + 0.01 * Vec3(N(rng), N(rng), N(rng)), &pf))
      pr.features.push_back(pf);
  }
  return pr;
}

// Reference: the stacked projected system, no compression, straight EKF equations.
void referenceUpdate(const Problem& pr, Eigen::MatrixXd* P, Eigen::VectorXd* dx) {
  const int n = pr.s.dim();
  int rows = 0;
  for (const auto& f : pr.features) rows += static_cast<int>(f.r.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, n);
  Eigen::VectorXd r(rows);
  int row = 0;
  for (const auto& f : pr.features) {
    const int fr = static_cast<int>(f.r.size());
    scatter(f, row, 0, &H);
    r.segment(row, fr) = f.r;
    row += fr;
  }
  const Eigen::MatrixXd S = H * pr.s.P * H.transpose() + kSigma * kSigma * Eigen::MatrixXd::Identity(rows, rows);
  const Eigen::MatrixXd K = pr.s.P * H.transpose() * S.inverse();
  *dx = K * r;
  const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * H;
  // Joseph form as the reference.
  *P = IKH * pr.s.P * IKH.transpose() + kSigma * kSigma * K * K.transpose();
}

// The production entry point (ekfUpdate, default options but the problem's noise) on *s.
bool productionUpdate(const Problem& pr, FilterState* s, UpdateStats* st) {
  UpdateOptions uo;
  uo.sigma2 = kSigma * kSigma;
  return ekfUpdate(pr.features, uo, s, st);
}

// The production update beside the reference one on the same problem.
struct UpdateComparison {
  bool ok = false;
  FilterState s;       // after ekfUpdate
  UpdateStats st;
  Eigen::VectorXd dx_ref;
  double eP = 0.0;     // |P - P_ref| / |P_ref|
};

UpdateComparison compareWithReference(const Problem& pr) {
  UpdateComparison c;
  Eigen::MatrixXd P_ref;
  referenceUpdate(pr, &P_ref, &c.dx_ref);
  c.s = pr.s;
  c.ok = productionUpdate(pr, &c.s, &c.st);
  c.eP = (c.s.P - P_ref).norm() / P_ref.norm();
  return c;
}
}  // namespace

class UpdateWithAndWithoutIntrinsics : public ::testing::TestWithParam<bool> {};

TEST_P(UpdateWithAndWithoutIntrinsics, CompressedEqualsUncompressed) {
  std::mt19937 rng(1);
  const Problem pr = randomProblem(rng, 12, 40, GetParam());
  ASSERT_EQ(pr.features.size(), 40u);
  ASSERT_EQ(pr.features[0].blocks.size(), GetParam() ? 2u + 3u : 1u + 3u);
  Eigen::MatrixXd P_ref;
  Eigen::VectorXd dx_ref;
  referenceUpdate(pr, &P_ref, &dx_ref);
  for (QrMethod m : {QrMethod::kDense, QrMethod::kSparse}) {
    // Run the production path on a copy, recover dx from the nominal change of a zero state.
    FilterState s = pr.s;
    int rows = 0;
    for (const auto& f : pr.features) rows += static_cast<int>(f.r.size());
    const int c0 = s.extrinsicIndex();
    const int nc = s.dim() - c0;
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, nc);
    Eigen::VectorXd r(rows);
    int row = 0;
    for (const auto& f : pr.features) {
      const int fr = static_cast<int>(f.r.size());
      scatter(f, row, c0, &H);
      r.segment(row, fr) = f.r;
      row += fr;
    }
    ASSERT_GT(rows, nc);  // the compression really reduces rows here
    Eigen::MatrixXd T;
    Eigen::VectorXd rc;
    if (m == QrMethod::kDense) compressDense(H, r, &T, &rc); else compressSparse(H, r, &T, &rc);
    EXPECT_EQ(T.rows(), nc);
    Eigen::VectorXd dx;
    ASSERT_TRUE(kalmanCorrection(T, rc, c0, kSigma * kSigma, &s.P, &dx, true));
    const double edx = (dx - dx_ref).norm() / dx_ref.norm();
    const double eP = (s.P - P_ref).norm() / P_ref.norm();
    std::printf("[update] %s QR: %d stacked rows -> %d; relative difference to the uncompressed update: dx %.2e, "
                "P %.2e\n", m == QrMethod::kDense ? "dense Householder" : "SPQR", rows, static_cast<int>(T.rows()),
                edx, eP);
    EXPECT_LT(edx, 1e-9);
    EXPECT_LT(eP, 1e-9);
  }
  // The full production entry point (auto choice, injection) gives the same covariance.
  FilterState s = pr.s;
  UpdateStats st;
  ASSERT_TRUE(productionUpdate(pr, &s, &st));
  EXPECT_LT((s.P - P_ref).norm() / P_ref.norm(), 1e-9);
  EXPECT_LT((s.clones[3].p_b_in_w - pr.s.clones[3].p_b_in_w - dx_ref.segment<3>(pr.s.cloneIndex(3) + 3)).norm(), 1e-12);
  if (GetParam()) {  // the intrinsics block is injected additively
    const CameraParameters moved = s.camera.parameters() - pr.s.camera.parameters();
    EXPECT_LT((moved - dx_ref.segment<8>(pr.s.intrinsicIndex())).norm(), 1e-12);
    EXPECT_GT(dx_ref.segment<8>(pr.s.intrinsicIndex()).norm(), 1e-6);
  }
}

TEST_P(UpdateWithAndWithoutIntrinsics, BlockSparseUpdateEqualsTheDenseOne) {
  // Fewer rows than columns: ekfUpdate skips the QR and forms P H' and H P H' block by block.
  std::mt19937 rng(4);
  const Problem pr = randomProblem(rng, 12, 5, GetParam());
  int rows = 0;
  for (const auto& f : pr.features) rows += static_cast<int>(f.r.size());
  ASSERT_LT(rows, pr.s.dim() - kImuErrorDim);
  const UpdateComparison c = compareWithReference(pr);
  ASSERT_TRUE(c.ok);
  const FilterState& s = c.s;
  const UpdateStats& st = c.st;
  const Eigen::VectorXd& dx_ref = c.dx_ref;
  EXPECT_EQ(st.rows_after_qr, rows);
  const double eP = c.eP;
  const Eigen::Vector3d dp = s.clones[5].p_b_in_w - pr.s.clones[5].p_b_in_w;
  const Eigen::Vector3d dp_ref = dx_ref.segment<3>(pr.s.cloneIndex(5) + 3);
  std::printf("[update] block-sparse, %d rows over %d columns: relative difference to the dense update P %.2e, "
              "clone position %.2e\n", rows, s.dim(), eP, (dp - dp_ref).norm() / dp_ref.norm());
  EXPECT_LT(eP, 1e-9);
  EXPECT_GT(dp_ref.norm(), 1e-6);
  EXPECT_LT((dp - dp_ref).norm(), 1e-9 * dp_ref.norm() + 1e-15);
  EXPECT_EQ(s.P, s.P.transpose());
}

TEST_P(UpdateWithAndWithoutIntrinsics, CompressedFeaturesWithLandmarkRowsEqualTheDenseUpdate) {
  // MSCKF rows outnumbering their columns are QR-compressed on their own; landmark observations
  // join uncompressed. Together they must still give the straight EKF update.
  std::mt19937 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  Problem pr = randomProblem(rng, 12, 40, GetParam());
  for (int k = 0; k < 4; ++k) {
    Landmark l;
    l.id = 100 + k;
    l.p_in_w = Vec3(0.4 * N(rng), 0.4 * N(rng), 4.0 + N(rng));
    l.p_in_w_fej = l.p_in_w;
    const int at = pr.s.cloneStart();
    const Eigen::MatrixXd A = 0.05 * Eigen::MatrixXd::Random(3, pr.s.dim());
    const Eigen::MatrixXd P_lx = A * pr.s.P;
    const Mat3 P_ll = A * pr.s.P * A.transpose() + 1e-4 * Mat3::Identity();
    insertLandmark(l, P_lx, P_ll, &pr.s);
    for (ProjectedFeature& f : pr.features) shiftColumns(at, 3, &f.blocks);
  }
  const int newest = static_cast<int>(pr.s.clones.size()) - 1;
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector2d z;
    ASSERT_TRUE(project(pr.s.clones[newest], pr.s.extrinsics, pr.s.landmarks[k].p_in_w, &z));
    ProjectedFeature pf;
    ASSERT_TRUE(buildLandmarkObservation(pr.s, k, newest, z + 3.0 * kSigma * Eigen::Vector2d(N(rng), N(rng)), &pf));
    pr.features.push_back(pf);
  }
  const UpdateComparison c = compareWithReference(pr);
  ASSERT_TRUE(c.ok);
  const FilterState& s = c.s;
  const UpdateStats& st = c.st;
  const Eigen::VectorXd& dx_ref = c.dx_ref;
  const int feature_cols = (GetParam() ? 8 : 0) + 6 + 6 * newest + 6;  // extrinsics, intrinsics, clones
  EXPECT_EQ(st.rows_after_qr, feature_cols + 8);  // compressed feature rows + 4 x 2 landmark rows
  const double eP = c.eP;
  const Vec3 dl = s.landmarks[2].p_in_w - pr.s.landmarks[2].p_in_w;
  const Vec3 dl_ref = dx_ref.segment<3>(pr.s.landmarkIndex(2));
  std::printf("[update] %d feature and landmark rows -> %d: relative difference to the dense update P %.2e, "
              "landmark %.2e\n", st.rows_stacked, st.rows_after_qr, eP, (dl - dl_ref).norm() / dl_ref.norm());
  EXPECT_LT(eP, 1e-9);
  EXPECT_GT(dl_ref.norm(), 1e-6);
  EXPECT_LT((dl - dl_ref).norm(), 1e-9 * dl_ref.norm());
}

INSTANTIATE_TEST_SUITE_P(Update, UpdateWithAndWithoutIntrinsics, ::testing::Bool());

TEST(Update, Avx2KernelsAgreeWithTheGenericOnes) {
  // The same updates (block-sparse and QR-compressed paths, with intrinsics) through both builds of
  // the correction kernels: equal to rounding, and both equal to the dense reference.
  if (!selectCorrectionKernels(CorrectionKernels::kAvx2)) {
    selectCorrectionKernels(CorrectionKernels::kAuto);
    GTEST_SKIP() << "no AVX2 + FMA kernels here (CPU or build): only the generic ones run";
  }
  int cases = 0;
  for (const int n_features : {5, 40}) {
    std::mt19937 rng(11 + n_features);
    const Problem pr = randomProblem(rng, 12, n_features, true);
    FilterState s_avx = pr.s, s_gen = pr.s;
    UpdateStats st_avx, st_gen;
    ASSERT_TRUE(selectCorrectionKernels(CorrectionKernels::kAvx2));
    EXPECT_STREQ(correctionKernelsInUse(), "avx2+fma");
    ASSERT_TRUE(productionUpdate(pr, &s_avx, &st_avx));
    ASSERT_TRUE(selectCorrectionKernels(CorrectionKernels::kGeneric));
    EXPECT_STREQ(correctionKernelsInUse(), "generic (sse2)");
    ASSERT_TRUE(productionUpdate(pr, &s_gen, &st_gen));
    EXPECT_EQ(st_avx.rows_after_qr, st_gen.rows_after_qr);
    const double eP = (s_avx.P - s_gen.P).norm() / s_gen.P.norm();
    const double ep = (s_avx.clones[5].p_b_in_w - s_gen.clones[5].p_b_in_w).norm() /
                      (s_gen.clones[5].p_b_in_w - pr.s.clones[5].p_b_in_w).norm();
    std::printf("[update] %d features, %d rows after QR: AVX2 vs generic kernels P %.2e, clone correction %.2e\n",
                static_cast<int>(pr.features.size()), st_gen.rows_after_qr, eP, ep);
    EXPECT_LT(eP, 1e-12);
    EXPECT_LT(ep, 1e-10);
    EXPECT_GT(eP + ep, 0.0) << "bit-identical: were the AVX2 kernels really called?";
    EXPECT_EQ(s_avx.P, s_avx.P.transpose());
    ++cases;
  }
  EXPECT_EQ(cases, 2);
  selectCorrectionKernels(CorrectionKernels::kAuto);
}

TEST(Update, NullspaceRemovesFeatureDependence) {
  // The projected residual must not change (to first order) when the feature estimate moves:
  // it is the component of the residual orthogonal to the column space of H_f.
  std::mt19937 rng(2);
  Problem pr = randomProblem(rng, 8, 0);
  const Vec3 p(0.2, -0.1, 4.0);
  std::vector<int> idx;
  std::vector<Eigen::Vector2d> uv;
  for (int k = 0; k < 8; ++k) {
    Eigen::Vector2d z;
    project(pr.s.clones[k], pr.s.extrinsics, p, &z);
    idx.push_back(k);
    uv.push_back(z + Eigen::Vector2d(1e-3 * (k % 3), -1e-3 * (k % 2)));
  }
  ProjectedFeature a, b;
  ASSERT_TRUE(buildProjectedFeature(pr.s, idx, uv, p, &a));
  ASSERT_TRUE(buildProjectedFeature(pr.s, idx, uv, p + Vec3(1e-4, -1e-4, 1e-4), &b));
  EXPECT_EQ(a.r.size(), 2 * 8 - 3);
  // |r| is ~1e-3; a 1e-4 m move changes the raw residual by ~3e-5, the projected one by O(1e-8).
  // The sign/basis of the nullspace may differ between the two; compare norms.
  EXPECT_NEAR(a.r.norm(), b.r.norm(), 1e-6);
}

TEST(Update, ChiSquareQuantiles) {
  const int dof[] = {1, 2, 3, 10, 17, 30, 100, 300};
  const double ref[] = {3.841459, 5.991465, 7.814728, 18.307038, 27.587112, 43.772972, 124.342113, 341.395138};
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(chi2Quantile(0.95, dof[i]), ref[i], 1e-5 * ref[i]) << dof[i];
    EXPECT_NEAR(chi2Cdf(chi2Quantile(0.95, dof[i]), dof[i]), 0.95, 1e-10);
  }
  const Chi2Table t(0.95, 50);
  EXPECT_NEAR(t(10), 18.307038, 1e-5);
  EXPECT_NEAR(t(300), 341.395138, 1e-3);  // beyond the table: computed on the fly
}

TEST(Update, GateRejectsOutlier) {
  std::mt19937 rng(3);
  Problem pr = randomProblem(rng, 8, 0);
  pr.s.P = Eigen::MatrixXd::Identity(pr.s.dim(), pr.s.dim()) * 1e-6;
  const Vec3 p(0.2, -0.1, 4.0);
  std::vector<int> idx;
  std::vector<Eigen::Vector2d> uv;
  std::normal_distribution<double> N(0.0, 1.0);
  for (int k = 0; k < 8; ++k) {
    Eigen::Vector2d z;
    project(pr.s.clones[k], pr.s.extrinsics, p, &z);
    idx.push_back(k);
    uv.push_back(z + kSigma * Eigen::Vector2d(N(rng), N(rng)));
  }
  const Chi2Table chi2;
  ProjectedFeature good, bad;
  ASSERT_TRUE(buildProjectedFeature(pr.s, idx, uv, p, &good));
  EXPECT_TRUE(passesGate(pr.s, kSigma * kSigma, 1.0, chi2, &good)) << good.gamma;
  uv[4] += Eigen::Vector2d(20 * kSigma, -15 * kSigma);
  ASSERT_TRUE(buildProjectedFeature(pr.s, idx, uv, p, &bad));
  EXPECT_FALSE(passesGate(pr.s, kSigma * kSigma, 1.0, chi2, &bad)) << bad.gamma;
  std::printf("[gate] inlier gamma %.1f, outlier gamma %.1f, threshold %.1f (dof 13)\n", good.gamma, bad.gamma, chi2(13));
}
