#include "mono_msckf/core/filter/update.h"

#include <algorithm>
#include <limits>

#include <Eigen/Dense>
#include <Eigen/SPQRSupport>
#include <Eigen/SparseCore>

#include "mono_msckf/core/filter/measurement.h"

namespace mono_msckf {

bool buildProjectedFeature(const FilterState& s, const std::vector<int>& clone_idx,
                           const std::vector<Eigen::Vector2d>& uv, const Vec3& p_f_in_w,
                           ProjectedFeature* out, LandmarkInit* init) {
  const int m = static_cast<int>(clone_idx.size());
  const int rows = 2 * m;
  if (rows <= 3) return false;
  const bool intr = s.estimate_intrinsics;
  out->blocks.clear();
  int cols = 0;
  auto add_block = [&](int index, int width) {
    out->blocks.push_back(ColumnBlock{index, width});
    cols += width;
  };
  if (s.estimate_extrinsics) add_block(s.extrinsicIndex(), 6);
  if (intr) add_block(s.intrinsicIndex(), s.intrinsicDim());
  const int c_clones = cols;  // column of the first clone block
  for (int k : clone_idx) add_block(s.cloneIndex(k), 6);

  // [H_x | H_f | r] together so one set of reflections projects all of it.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, cols + 4);
  const int cf = cols;
  const int nk = s.intrinsicDim();
  ObservationJacobian J;
  Eigen::Matrix2d W;
  Mat28 H_theta;
  for (int i = 0; i < m; ++i) {
    const bool ok = s.use_fej ? observeFej(s.clones[clone_idx[i]], s.extrinsics, p_f_in_w, uv[i], &J)
                              : observe(s.clones[clone_idx[i]], s.extrinsics, p_f_in_w, uv[i], &J);
    if (!ok) return false;
    A.block<2, 6>(2 * i, c_clones + 6 * i) = J.H_clone;
    if (s.estimate_extrinsics) A.block<2, 6>(2 * i, 0) = J.H_extrinsic;
    A.block<2, 3>(2 * i, cf) = J.H_feature;
    A.block<2, 1>(2 * i, cf + 3) = J.residual;
    if (observationWhitening(s, uv[i] - J.residual, &W, &H_theta)) {
      A.middleRows<2>(2 * i) = (W * A.middleRows<2>(2 * i)).eval();
      // Whitened, H_theta = (d px/d u)^-1 d px/d theta (intrinsicJacobian) becomes (d px/d theta) / f.
      if (intr) A.block(2 * i, c_clones - nk, 2, nk) = H_theta.leftCols(nk);
    }
  }
  // Left nullspace of H_f: Householder QR of H_f, Q' applied to everything; rows 3.. of Q' span
  // the left nullspace (Q' H_f = [R; 0]).
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(A.block(0, cf, rows, 3));
  Eigen::MatrixXd B(rows, cf + 1);
  B << A.leftCols(cf), A.col(cf + 3);
  B.applyOnTheLeft(qr.householderQ().transpose());
  out->H = B.block(3, 0, rows - 3, cf);
  out->r = B.block(3, cf, rows - 3, 1);
  if (init) {
    init->blocks = out->blocks;
    init->H_x = B.topLeftCorner(3, cf);
    init->r = B.block<3, 1>(0, cf);
    init->R_f = qr.matrixQR().topLeftCorner<3, 3>().triangularView<Eigen::Upper>();
  }
  return true;
}

bool passesGate(const FilterState& s, double sigma2, double multiplier, const Chi2Table& chi2,
                ProjectedFeature* f) {
  const int n = static_cast<int>(f->H.cols());
  Eigen::MatrixXd Psub(n, n);
  for (int a = 0, ca = 0; a < static_cast<int>(f->blocks.size()); ca += f->blocks[a].width, ++a)
    for (int b = 0, cb = 0; b < static_cast<int>(f->blocks.size()); cb += f->blocks[b].width, ++b)
      Psub.block(ca, cb, f->blocks[a].width, f->blocks[b].width) =
          s.P.block(f->blocks[a].index, f->blocks[b].index, f->blocks[a].width, f->blocks[b].width);
  Eigen::MatrixXd S = f->H * Psub.selfadjointView<Eigen::Lower>() * f->H.transpose();
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) {
    f->gamma = std::numeric_limits<double>::quiet_NaN();
    return false;
  }
  f->gamma = f->r.dot(llt.solve(f->r));
  const int dof = static_cast<int>(f->r.size());
  return f->gamma < multiplier * chi2(dof);
}

void compressDense(const Eigen::MatrixXd& H, const Eigen::VectorXd& r, Eigen::MatrixXd* T, Eigen::VectorXd* rc) {
  const int m = static_cast<int>(H.rows()), n = static_cast<int>(H.cols());
  const int k = std::min(m, n);
  Eigen::MatrixXd A(m, n + 1);
  A << H, r;
  // In-place Householder: reflectors are applied to the r column too, so Q'r falls out.
  Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(A);
  *T = A.topLeftCorner(k, n).triangularView<Eigen::Upper>();
  // The last column of the factored A is not Q'r (HouseholderQR factors all n+1 columns), but the
  // factorization of [H r] is [R_H  Q'r_top; 0 rho]: its top-right column is exactly Q'r restricted
  // to the first k rows.
  *rc = A.block(0, n, k, 1);
}

void compressSparse(const Eigen::MatrixXd& H, const Eigen::VectorXd& r, Eigen::MatrixXd* T, Eigen::VectorXd* rc) {
  const int m = static_cast<int>(H.rows()), n = static_cast<int>(H.cols());
  const int k = std::min(m, n);
  Eigen::SparseMatrix<double> A = H.sparseView();
  A.makeCompressed();
  Eigen::SPQR<Eigen::SparseMatrix<double>> spqr;
  spqr.setSPQROrdering(SPQR_ORDERING_FIXED);  // keep the column order: T is then directly usable
  spqr.setPivotThreshold(-1.0);               // no rank detection: keep every column
  spqr.compute(A);
  const Eigen::VectorXd qtr = spqr.matrixQ().transpose() * r;
  Eigen::MatrixXd R = Eigen::MatrixXd(spqr.matrixR());
  *T = R.topRows(std::min<int>(k, static_cast<int>(R.rows())));
  if (T->rows() < k) {
    Eigen::MatrixXd Tk = Eigen::MatrixXd::Zero(k, n);
    Tk.topRows(T->rows()) = *T;
    *T = Tk;
  }
  *rc = qtr.head(k);
}

bool kalmanCorrection(const Eigen::MatrixXd& T, const Eigen::VectorXd& r, int c0, double sigma2,
                      Eigen::MatrixXd* P, Eigen::VectorXd* dx, bool upper_triangular) {
  const int nc = static_cast<int>(T.cols());
  const int k = upper_triangular && T.rows() == T.cols() ? nc : -1;
  // H = [0 T 0]: P H' = P(:, c0:c0+nc) T'. The QR factor is upper triangular: use it.
  const int rows = static_cast<int>(T.rows());
  Eigen::MatrixXd PHt(P->rows(), rows);
  if (k == nc) {
    PHt.noalias() = P->middleCols(c0, nc) * T.transpose().triangularView<Eigen::Lower>();
  } else {
    PHt.noalias() = P->middleCols(c0, nc) * T.transpose();
  }
  Eigen::MatrixXd S(rows, rows);
  if (k == nc) {
    S.noalias() = T.triangularView<Eigen::Upper>() * PHt.middleRows(c0, nc);
  } else {
    S.noalias() = T * PHt.middleRows(c0, nc);
  }
  S.diagonal().array() += sigma2;
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(S);  // in place: S = L L'
  if (llt.info() != Eigen::Success) return false;
  // With X = L^-1 (P H')':  K S K' = X' X and dx = K r = X' (L^-1 r). One triangular solve and a
  // symmetric rank-k update instead of forming K: about half the flops of the textbook form.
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

bool ekfUpdate(const std::vector<ProjectedFeature>& features, const UpdateOptions& opt, FilterState* s,
               UpdateStats* stats) {
  UpdateStats st;
  if (features.empty()) {
    if (stats) *stats = st;
    return false;
  }
  // The stacked matrix skips the IMU block: the camera does not observe it directly.
  const int c0 = kImuErrorDim;  // first non-IMU column (extrinsics, intrinsics, t_d or the first clone)
  const int n_non_imu = s->dim() - c0;
  int rows = 0;
  for (const auto& f : features) rows += static_cast<int>(f.r.size());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, n_non_imu);
  Eigen::VectorXd r(rows);
  int row = 0;
  for (const auto& f : features) {
    const int fr = static_cast<int>(f.r.size());
    int col = 0;
    for (const ColumnBlock& b : f.blocks) {
      H.block(row, b.index - c0, fr, b.width) = f.H.block(0, col, fr, b.width);
      col += b.width;
    }
    r.segment(row, fr) = f.r;
    row += fr;
  }
  st.rows_stacked = rows;

  Eigen::MatrixXd T;
  Eigen::VectorXd rc;
  if (rows > n_non_imu) {
    bool sparse = opt.qr == QrMethod::kSparse;
    if (opt.qr == QrMethod::kAuto && rows >= opt.sparse_min_rows) {
      const double nnz = static_cast<double>((H.array() != 0.0).count());
      sparse = nnz / (static_cast<double>(rows) * n_non_imu) < opt.max_density_for_sparse;
    }
    if (sparse) compressSparse(H, r, &T, &rc); else compressDense(H, r, &T, &rc);
    st.used_sparse_qr = sparse;
  } else {
    T = std::move(H);
    rc = std::move(r);
  }
  st.rows_after_qr = static_cast<int>(T.rows());
  Eigen::VectorXd dx;
  const bool ok = kalmanCorrection(T, rc, c0, opt.sigma2, &s->P, &dx, rows > n_non_imu);
  if (ok) injectErrorState(dx, s);
  if (stats) *stats = st;
  return ok;
}

}  // namespace mono_msckf
