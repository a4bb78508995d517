// The EKF correction kernels (the n^2 m part of every update: P H', H P H', the Cholesky of S, the
// triangular solve and the rank-m covariance update), compiled twice: into the core for any x86-64
// (SSE2) CPU, namespace kernels_generic, and with AVX2 + FMA into libmono_msckf_kernels_avx2.so,
// namespace kernels_avx2 (CMakeLists.txt). filter/update.cpp picks one at run time by what the CPU
// can do. The AVX2 build assumes no more than 16-byte alignment (EIGEN_MAX_ALIGN_BYTES=16, as the
// core's own allocations) and hides its Eigen instantiations (-fvisibility=hidden), so that the two
// builds share matrices but no code. Its allocator differs from the core's (Eigen aligns to 32 bytes
// under AVX): it must never resize or free a matrix it was handed. P and dx come sized (dx by the
// caller) and are written in place; everything it allocates it frees itself.
#include "correction_kernel.h"

#include <Eigen/Dense>

namespace mono_msckf {
namespace MONO_MSCKF_KERNEL_NS {
namespace {

// Given PHt = P H' and S = H P H' + sigma2 I (lower triangle used, overwritten), applies the EKF
// update. With X = L^-1 (P H')' (S = L L'):  K S K' = X' X and dx = K r = X' (L^-1 r). One
// triangular solve and a symmetric rank-k update instead of forming K: about half the flops of the
// textbook form.
bool correctWithGain(const Eigen::MatrixXd& PHt, Eigen::MatrixXd* S, const Eigen::VectorXd& r, Eigen::MatrixXd* P,
                     Eigen::VectorXd* dx) {
  if (dx->size() != P->rows()) return false;  // never resized here (see the top of this file)
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(*S);  // in place: S = L L'
  if (llt.info() != Eigen::Success) return false;
  Eigen::MatrixXd X = PHt.transpose();
  llt.matrixL().solveInPlace(X);
  Eigen::VectorXd y = r;
  llt.matrixL().solveInPlace(y);
  dx->noalias() = X.transpose() * y;
  P->selfadjointView<Eigen::Lower>().rankUpdate(X.transpose(), -1.0);
  // Mirror the updated lower triangle: P stays exactly symmetric.
  P->triangularView<Eigen::StrictlyUpper>() = P->transpose();
  return true;
}

// A feature's blocks with neighbours merged ([index, index + width) runs that touch become one):
// fewer, wider products.
struct MergedBlock {
  int index, width, col;  // col: first column of the run in the feature's compact H
};

void mergeBlocks(const std::vector<ColumnBlock>& blocks, std::vector<MergedBlock>* out) {
  out->clear();
  int col = 0;
  for (const ColumnBlock& b : blocks) {
    if (!out->empty() && out->back().index + out->back().width == b.index)
      out->back().width += b.width;
    else
      out->push_back(MergedBlock{b.index, b.width, col});
    col += b.width;
  }
}

// The update without stacking H: each feature's rows are nonzero only on its blocks, so P H' and
// H P H' are sums of block products (flops ~ nnz(H) instead of rows x state dimension); the result
// equals the dense one.
}  // namespace

MONO_MSCKF_KERNEL_API bool blockSparseCorrection(const std::vector<const ProjectedFeature*>& features, int rows,
                                                double sigma2, Eigen::MatrixXd* P, Eigen::VectorXd* dx) {
  const int n = static_cast<int>(P->rows());
  std::vector<std::vector<MergedBlock>> merged(features.size());
  for (std::size_t f = 0; f < features.size(); ++f) mergeBlocks(features[f]->blocks, &merged[f]);
  Eigen::MatrixXd PHt = Eigen::MatrixXd::Zero(n, rows);
  Eigen::VectorXd r(rows);
  for (std::size_t f = 0, row = 0; f < features.size(); row += features[f]->r.size(), ++f) {
    const int fr = static_cast<int>(features[f]->r.size());
    r.segment(row, fr) = features[f]->r;
    for (const MergedBlock& b : merged[f])
      PHt.middleCols(row, fr).noalias() += P->middleCols(b.index, b.width) * features[f]->H.middleCols(b.col, b.width).transpose();
  }
  // Lower triangle of S, a block row at a time: S(f, 0..f) = H_f (P H')(blocks of f, 0..f).
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(rows, rows);
  for (std::size_t f = 0, row = 0; f < features.size(); row += features[f]->r.size(), ++f) {
    const int fr = static_cast<int>(features[f]->r.size());
    const int upto = static_cast<int>(row) + fr;
    for (const MergedBlock& b : merged[f])
      S.block(row, 0, fr, upto).noalias() += features[f]->H.middleCols(b.col, b.width) * PHt.block(b.index, 0, b.width, upto);
  }
  S.diagonal().array() += sigma2;
  return correctWithGain(PHt, &S, r, P, dx);
}

MONO_MSCKF_KERNEL_API bool kalmanCorrection(const Eigen::MatrixXd& T, const Eigen::VectorXd& r, int c0, double sigma2,
                      Eigen::MatrixXd* P, Eigen::VectorXd* dx, bool upper_triangular) {
  const int nc = static_cast<int>(T.cols());
  const bool triangular = upper_triangular && T.rows() == T.cols();
  // H = [0 T 0]: P H' = P(:, c0:c0+nc) T'. The QR factor is upper triangular: use it.
  const int rows = static_cast<int>(T.rows());
  Eigen::MatrixXd PHt(P->rows(), rows);
  if (triangular) {
    PHt.noalias() = P->middleCols(c0, nc) * T.transpose().triangularView<Eigen::Lower>();
  } else {
    PHt.noalias() = P->middleCols(c0, nc) * T.transpose();
  }
  Eigen::MatrixXd S(rows, rows);
  if (triangular) {
    S.noalias() = T.triangularView<Eigen::Upper>() * PHt.middleRows(c0, nc);
  } else {
    S.noalias() = T * PHt.middleRows(c0, nc);
  }
  S.diagonal().array() += sigma2;
  return correctWithGain(PHt, &S, r, P, dx);
}

}  // namespace MONO_MSCKF_KERNEL_NS
}  // namespace mono_msckf
