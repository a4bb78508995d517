#include "mono_msckf/core/filter/update.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <Eigen/Dense>
#include <Eigen/SPQRSupport>
#include <Eigen/SparseCore>

#include "correction_kernel.h"
#include "mono_msckf/core/cpu_features.h"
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

namespace {

// The features that touch no landmark column (MSCKF features: extrinsics, intrinsics, clones),
// stacked over the union of their columns and QR-compressed into one system when they have more
// rows than that union has columns. Landmark observations (2 rows over ~23 columns each) would
// widen the union by 3 columns per landmark and gain nothing from a QR: they are left out.
// False: nothing to compress (fewer rows than columns).
bool compressFeatureRows(const std::vector<ProjectedFeature>& features, const FilterState& s, const UpdateOptions& opt,
                         std::vector<const ProjectedFeature*>* rest, ProjectedFeature* compressed, UpdateStats* st) {
  const int l0 = s.landmarkStart(), l1 = s.cloneStart();
  std::vector<int> compact(s.dim(), -1);  // state column -> column of the stacked system, -1: unused
  std::vector<const ProjectedFeature*> group;
  int rows = 0;
  for (const ProjectedFeature& f : features) {
    const bool on_landmark = std::any_of(f.blocks.begin(), f.blocks.end(),
                                         [&](const ColumnBlock& b) { return b.index < l1 && b.index + b.width > l0; });
    if (on_landmark) {
      rest->push_back(&f);
      continue;
    }
    group.push_back(&f);
    rows += static_cast<int>(f.r.size());
    for (const ColumnBlock& b : f.blocks) std::fill(compact.begin() + b.index, compact.begin() + b.index + b.width, 0);
  }
  compressed->blocks.clear();
  int cols = 0;
  for (int c = 0; c < s.dim(); ++c) {
    if (compact[c] < 0) continue;
    compact[c] = cols++;
    if (!compressed->blocks.empty() && compressed->blocks.back().index + compressed->blocks.back().width == c)
      ++compressed->blocks.back().width;
    else
      compressed->blocks.push_back(ColumnBlock{c, 1});
  }
  if (rows <= cols) {
    rest->insert(rest->end(), group.begin(), group.end());
    return false;
  }
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd r(rows);
  int row = 0;
  for (const ProjectedFeature* f : group) {
    const int fr = static_cast<int>(f->r.size());
    int col = 0;
    for (const ColumnBlock& b : f->blocks) {
      H.block(row, compact[b.index], fr, b.width) += f->H.middleCols(col, b.width);  // as the block products add
      col += b.width;
    }
    r.segment(row, fr) = f->r;
    row += fr;
  }
  bool sparse = opt.qr == QrMethod::kSparse;
  if (opt.qr == QrMethod::kAuto && rows >= opt.sparse_min_rows) {  // density over the features' own columns
    const double nnz = static_cast<double>((H.array() != 0.0).count());
    sparse = nnz / (static_cast<double>(rows) * cols) < opt.max_density_for_sparse;
  }
  if (sparse) compressSparse(H, r, &compressed->H, &compressed->r); else compressDense(H, r, &compressed->H, &compressed->r);
  st->used_sparse_qr = sparse;
  st->rows_after_qr += static_cast<int>(compressed->r.size()) - rows;
  return true;
}

}  // namespace

namespace {

// The AVX2 kernel library is built and this CPU can run it.
bool avx2KernelsUsable() {
#if defined(MONO_MSCKF_HAVE_AVX2_KERNELS)
  return cpuHasAvx2Fma();
#else
  return false;
#endif
}

// The kernels in use: AVX2 when available unless MONO_MSCKF_KERNELS=generic (set before start).
std::atomic<bool>& avx2Selected() {
  static std::atomic<bool> selected([] {
    const char* forced = std::getenv("MONO_MSCKF_KERNELS");
    return avx2KernelsUsable() && !(forced && std::strcmp(forced, "generic") == 0);
  }());
  return selected;
}

bool blockSparseCorrection(const std::vector<const ProjectedFeature*>& features, int rows, double sigma2,
                           Eigen::MatrixXd* P, Eigen::VectorXd* dx) {
  dx->resize(P->rows());  // sized here: the AVX2 library must not (re)allocate what the core frees
#ifdef MONO_MSCKF_HAVE_AVX2_KERNELS
  if (avx2Selected().load(std::memory_order_relaxed))
    return kernels_avx2::blockSparseCorrection(features, rows, sigma2, P, dx);
#endif
  return kernels_generic::blockSparseCorrection(features, rows, sigma2, P, dx);
}

}  // namespace

bool selectCorrectionKernels(CorrectionKernels k) {
  const bool avx2 = k == CorrectionKernels::kAvx2 || (k == CorrectionKernels::kAuto && avx2KernelsUsable());
  if (avx2 && !avx2KernelsUsable()) return false;
  avx2Selected().store(avx2);
  return true;
}

const char* correctionKernelsInUse() { return avx2Selected().load() ? "avx2+fma" : "generic (sse2)"; }

bool kalmanCorrection(const Eigen::MatrixXd& T, const Eigen::VectorXd& r, int c0, double sigma2,
                      Eigen::MatrixXd* P, Eigen::VectorXd* dx, bool upper_triangular) {
  dx->resize(P->rows());
#ifdef MONO_MSCKF_HAVE_AVX2_KERNELS
  if (avx2Selected().load(std::memory_order_relaxed))
    return kernels_avx2::kalmanCorrection(T, r, c0, sigma2, P, dx, upper_triangular);
#endif
  return kernels_generic::kalmanCorrection(T, r, c0, sigma2, P, dx, upper_triangular);
}

bool ekfUpdate(const std::vector<ProjectedFeature>& features, const UpdateOptions& opt, FilterState* s,
               UpdateStats* stats) {
  UpdateStats st;
  if (features.empty()) {
    if (stats) *stats = st;
    return false;
  }
  for (const auto& f : features) st.rows_stacked += static_cast<int>(f.r.size());
  st.rows_after_qr = st.rows_stacked;
  std::vector<const ProjectedFeature*> systems;
  ProjectedFeature compressed;
  if (compressFeatureRows(features, *s, opt, &systems, &compressed, &st)) systems.push_back(&compressed);
  Eigen::VectorXd dx;
  const bool ok = blockSparseCorrection(systems, st.rows_after_qr, opt.sigma2, &s->P, &dx);
  if (ok) injectErrorState(dx, s);
  if (stats) *stats = st;
  return ok;
}

}  // namespace mono_msckf
