// MSCKF measurement update (paper 6.1): per feature, stack the linearized reprojection residuals,
// project them onto the left nullspace of the feature Jacobian (Householder), gate them with a
// Mahalanobis chi-square test, stack the survivors, compress the stack with QR (dense Householder
// or SuiteSparse SPQR) and run the EKF update with a symmetrized covariance.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/filter/chi2.h"
#include "mono_msckf/core/filter/state.h"

namespace mono_msckf {

// A run of error-state columns: [index, index + width).
struct ColumnBlock {
  int index = 0;
  int width = 0;
};

// Residual rows of one feature after the nullspace projection, over a compact set of column
// blocks of the error state (the extrinsics and the intrinsics, if estimated, and the clones that
// saw the feature).
struct ProjectedFeature {
  std::vector<ColumnBlock> blocks;
  Eigen::MatrixXd H;         // rows x (sum of the block widths), blocks side by side
  Eigen::VectorXd r;
  double gamma = 0.0;        // Mahalanobis distance r' S^-1 r
};

// The rows of a feature's system that the nullspace projection leaves out (Q1' of H_f = Q [R_f; 0]):
// r1 = H_x dx + R_f df + n1. They determine the point; a SLAM feature is initialized from them
// (filter/landmark_update.h).
struct LandmarkInit {
  std::vector<ColumnBlock> blocks;  // as the ProjectedFeature's
  Eigen::MatrixXd H_x;              // 3 x (sum of the block widths)
  Mat3 R_f = Mat3::Identity();      // upper triangular
  Vec3 r = Vec3::Zero();
};

// Builds the projected system of a feature at p_f_in_w seen in clones clone_idx (window indices)
// at normalized coordinates uv (undistorted under s.camera). False if the point is behind a camera
// or too few rows remain.
// With a lens (s.camera has a resolution), each observation's rows (residual and Jacobians) are
// multiplied by W = (d px / d u) / f at the predicted projection: pixel noise sigma_px, which a
// distorting lens maps to anisotropic and position-dependent normalized noise, becomes isotropic
// sigma_px / f again (the pixel-space model, scaled by 1/f). H_theta (s.estimate_intrinsics) is
// evaluated there too: at the measurement it would carry the measurement noise, correlated with the
// residual, and bias the focal lengths (measured: +2 % in 20 s at 1 px noise).
// init (optional): the three rows the projection leaves out, for a SLAM feature's initialization.
bool buildProjectedFeature(const FilterState& s, const std::vector<int>& clone_idx,
                           const std::vector<Eigen::Vector2d>& uv, const Vec3& p_f_in_w,
                           ProjectedFeature* out, LandmarkInit* init = nullptr);

// Mahalanobis test: gamma = r' (H P H' + sigma2 I)^-1 r < multiplier * chi2_0.95(rows).
// f->gamma is NaN when S is not positive definite (the feature then fails).
bool passesGate(const FilterState& s, double sigma2, double multiplier, const Chi2Table& chi2,
                ProjectedFeature* f);

enum class QrMethod { kAuto, kDense, kSparse };

struct UpdateOptions {
  double sigma2 = 1.0 / (460.0 * 460.0);   // variance of one normalized image coordinate
  QrMethod qr = QrMethod::kAuto;
  // kAuto: SPQR when the stacked MSCKF rows (over their own columns) are at least this many AND sparser than
  // max_density_for_sparse; dense Householder otherwise. bench_backend: dense Householder was
  // 3-8x faster than SPQR at every measured size (150-2400 rows, 66-186 columns; MSCKF stacks are
  // only block-sparse), so SPQR is kept for stacks beyond anything measured.
  int sparse_min_rows = 5000;
  double max_density_for_sparse = 0.3;
};

struct UpdateStats {
  int rows_stacked = 0;
  int rows_after_qr = 0;
  bool used_sparse_qr = false;
};

// Applies the EKF update of the features to P and injects the correction into the nominal state.
// The features that touch no landmark (MSCKF features) are stacked over the union of their columns
// and QR-compressed when they have more rows than it has columns; landmark observations (2 rows
// over ~23 of ~250 columns) are not. Nothing is stacked to full width: P H' and H P H' are formed
// block by block from each system's compact H, which gives the dense update in fewer flops.
// False when nothing was updated (no rows, or the innovation covariance was not positive definite).
bool ekfUpdate(const std::vector<ProjectedFeature>& features, const UpdateOptions& opt, FilterState* s,
               UpdateStats* stats);

// The compression step alone (exposed for tests and benchmarks): given stacked H (m x n) and r,
// returns T (k x n) and r' (k) with k = min(m, n) such that T'T = H'H and T'r' = H'r.
void compressDense(const Eigen::MatrixXd& H, const Eigen::VectorXd& r, Eigen::MatrixXd* T, Eigen::VectorXd* rc);
void compressSparse(const Eigen::MatrixXd& H, const Eigen::VectorXd& r, Eigen::MatrixXd* T, Eigen::VectorXd* rc);

// EKF update on the columns [c0, c0 + T.cols()) of the error state, noise sigma2 I.
// Returns dx; P is updated and kept exactly symmetric. False if S is not positive definite.
// upper_triangular: T is a square QR factor (its zero lower triangle is skipped).
bool kalmanCorrection(const Eigen::MatrixXd& T, const Eigen::VectorXd& r, int c0, double sigma2,
                      Eigen::MatrixXd* P, Eigen::VectorXd* dx, bool upper_triangular = false);

// The correction (P H', H P H', Cholesky, triangular solve, rank-m covariance update: most of the
// back-end's time) runs in one of two builds of the same code: AVX2 + FMA, chosen on CPUs that have
// them when libmono_msckf_kernels_avx2 was built (x86-64, MONO_MSCKF_NATIVE off), else the generic
// x86-64 (SSE2) one. The environment variable MONO_MSCKF_KERNELS=generic forces the generic build.
// Results agree to rounding (FMA), not bit for bit. Process-wide; the setter is for tests and
// benchmarks (false: the requested build cannot run here).
enum class CorrectionKernels { kAuto, kGeneric, kAvx2 };
bool selectCorrectionKernels(CorrectionKernels k);
const char* correctionKernelsInUse();

}  // namespace mono_msckf
