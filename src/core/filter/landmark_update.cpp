#include "mono_msckf/core/filter/landmark_update.h"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "mono_msckf/core/filter/measurement.h"

namespace mono_msckf {

bool initializeLandmark(std::uint64_t id, const Vec3& p_f_in_w, const LandmarkInit& init, double sigma2,
                        const Vec3& p_cam_in_w, double max_relative_std, FilterState* s) {
  if (!(std::fabs(init.R_f.diagonal().prod()) > 0.0)) return false;
  const Mat3 R_inv = init.R_f.triangularView<Eigen::Upper>().solve(Mat3::Identity());
  const Eigen::MatrixXd J = -R_inv * init.H_x;  // d p / d x over the blocks
  const int n = s->dim();
  Eigen::MatrixXd P_lx = Eigen::MatrixXd::Zero(3, n);
  for (int b = 0, col = 0; b < static_cast<int>(init.blocks.size()); col += init.blocks[b].width, ++b)
    P_lx.noalias() += J.middleCols(col, init.blocks[b].width) * s->P.middleRows(init.blocks[b].index, init.blocks[b].width);
  Mat3 P_ll = sigma2 * R_inv * R_inv.transpose();
  for (int b = 0, col = 0; b < static_cast<int>(init.blocks.size()); col += init.blocks[b].width, ++b)
    P_ll.noalias() += P_lx.middleCols(init.blocks[b].index, init.blocks[b].width) *
                      J.middleCols(col, init.blocks[b].width).transpose();
  Landmark l;
  l.id = id;
  l.p_in_w = p_f_in_w + R_inv * init.r;
  l.p_in_w_fej = l.p_in_w;
  if (!l.p_in_w.allFinite() || !P_lx.allFinite() || !P_ll.allFinite()) return false;
  if (!(std::sqrt(std::max(0.0, P_ll.trace())) <= max_relative_std * (l.p_in_w - p_cam_in_w).norm())) return false;
  insertLandmark(l, P_lx, P_ll, s);
  return true;
}

bool buildLandmarkObservation(const FilterState& s, int landmark_k, int k_clone, const Eigen::Vector2d& uv,
                              ProjectedFeature* out) {
  const Landmark& l = s.landmarks[landmark_k];
  const Clone& c = s.clones[k_clone];
  ObservationJacobian J;
  const bool ok = s.use_fej ? observeFej(c, s.extrinsics, l.p_in_w, uv, &J, &l.p_in_w_fej)
                            : observe(c, s.extrinsics, l.p_in_w, uv, &J);
  if (!ok) return false;
  const int nk = s.intrinsicDim();
  const int cols = (s.estimate_extrinsics ? 6 : 0) + nk + 6 + 3;
  out->blocks.clear();
  out->H.setZero(2, cols);
  int col = 0;
  if (s.estimate_extrinsics) {
    out->blocks.push_back(ColumnBlock{s.extrinsicIndex(), 6});
    out->H.middleCols<6>(col) = J.H_extrinsic;
    col += 6;
  }
  const int c_intr = col;
  if (nk > 0) {
    out->blocks.push_back(ColumnBlock{s.intrinsicIndex(), nk});
    col += nk;
  }
  out->blocks.push_back(ColumnBlock{s.cloneIndex(k_clone), 6});
  out->H.middleCols<6>(col) = J.H_clone;
  col += 6;
  out->blocks.push_back(ColumnBlock{s.landmarkIndex(landmark_k), 3});
  out->H.middleCols<3>(col) = J.H_feature;
  out->r = J.residual;
  Eigen::Matrix2d W;
  Mat28 H_theta;
  if (observationWhitening(s, uv - J.residual, &W, &H_theta)) {
    out->H = (W * out->H).eval();
    out->r = (W * out->r).eval();
    if (nk > 0) out->H.middleCols(c_intr, nk) = H_theta.leftCols(nk);
  }
  return true;
}

void shiftColumns(int from, int delta, std::vector<ColumnBlock>* blocks) {
  for (ColumnBlock& b : *blocks)
    if (b.index >= from) b.index += delta;
}

}  // namespace mono_msckf
