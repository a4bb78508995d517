#include "mono_msckf/core/filter/state.h"

#include <algorithm>
#include <utility>
#include <vector>

namespace mono_msckf {

int FilterState::findClone(std::uint64_t id) const {
  auto it = std::lower_bound(clones.begin(), clones.end(), id,
                             [](const Clone& c, std::uint64_t v) { return c.id < v; });
  if (it == clones.end() || it->id != id) return -1;
  return static_cast<int>(it - clones.begin());
}

int FilterState::findLandmark(std::uint64_t id) const {
  for (std::size_t k = 0; k < landmarks.size(); ++k)
    if (landmarks[k].id == id) return static_cast<int>(k);
  return -1;
}

CameraPose cameraPose(const Clone& c, const Extrinsics& e) {
  const Mat3 R_w_b = c.q_w_b.toRotationMatrix();
  CameraPose cam;
  cam.R_w_c = R_w_b * e.q_b_c.toRotationMatrix();
  cam.p_c_in_w = c.p_b_in_w + R_w_b * e.p_c_in_b;
  return cam;
}

namespace {
// Left (world-frame) correction of a rotation: q <- Exp(dtheta) (x) q.
Quaternion correctLeft(const Quaternion& q, const Vec3& dtheta) {
  return (Quaternion::exp(dtheta) * q).normalized();
}
}  // namespace

void injectErrorState(const Eigen::VectorXd& dx, FilterState* s) {
  s->imu = applyImuError(s->imu, dx.head<kImuErrorDim>());
  if (s->estimate_extrinsics) {
    const int e = s->extrinsicIndex();
    s->extrinsics.q_b_c = correctLeft(s->extrinsics.q_b_c, dx.segment<3>(e));
    s->extrinsics.p_c_in_b += dx.segment<3>(e + 3);
  }
  if (s->estimate_intrinsics) {
    CameraParameters theta = s->camera.parameters();
    theta.head(s->intrinsicDim()) += dx.segment(s->intrinsicIndex(), s->intrinsicDim());
    s->camera.setParameters(theta);
  }
  if (s->estimate_time_offset) s->time_offset_s += dx(s->timeOffsetIndex());
  for (std::size_t k = 0; k < s->landmarks.size(); ++k)
    s->landmarks[k].p_in_w += dx.segment<3>(s->landmarkIndex(static_cast<int>(k)));
  for (std::size_t k = 0; k < s->clones.size(); ++k) {
    const int i = s->cloneIndex(static_cast<int>(k));
    s->clones[k].q_w_b = correctLeft(s->clones[k].q_w_b, dx.segment<3>(i));
    s->clones[k].p_b_in_w += dx.segment<3>(i + 3);
  }
}

namespace {
// Removes the rows and columns of the blocks (sorted, disjoint) from P with one copy: the kept runs
// of indices are copied pairwise into a new matrix.
void removeBlocks(const std::vector<std::pair<int, int>>& blocks, Eigen::MatrixXd* P) {
  const int n = static_cast<int>(P->rows());
  std::vector<std::pair<int, int>> keep;  // [begin, length) runs of kept indices
  int at = 0, removed = 0;
  for (const auto& b : blocks) {
    if (b.first > at) keep.emplace_back(at, b.first - at);
    at = b.first + b.second;
    removed += b.second;
  }
  if (at < n) keep.emplace_back(at, n - at);
  Eigen::MatrixXd Q(n - removed, n - removed);
  for (int r = 0, qr = 0; r < static_cast<int>(keep.size()); qr += keep[r].second, ++r)
    for (int c = 0, qc = 0; c < static_cast<int>(keep.size()); qc += keep[c].second, ++c)
      Q.block(qr, qc, keep[r].second, keep[c].second) = P->block(keep[r].first, keep[c].first, keep[r].second, keep[c].second);
  *P = std::move(Q);
}
}  // namespace

void removeClone(int k, FilterState* s) {
  removeBlocks({{s->cloneIndex(k), 6}}, &s->P);
  s->clones.erase(s->clones.begin() + k);
}

void removeLandmark(int k, FilterState* s) { removeLandmarks({k}, s); }

void removeLandmarks(std::vector<int> ks, FilterState* s) {
  if (ks.empty()) return;
  std::sort(ks.begin(), ks.end());
  ks.erase(std::unique(ks.begin(), ks.end()), ks.end());
  std::vector<std::pair<int, int>> blocks;
  for (int k : ks) blocks.emplace_back(s->landmarkIndex(k), 3);
  removeBlocks(blocks, &s->P);
  for (auto k = ks.rbegin(); k != ks.rend(); ++k) s->landmarks.erase(s->landmarks.begin() + *k);
}

void insertLandmark(const Landmark& l, const Eigen::MatrixXd& P_lx, const Mat3& P_ll, FilterState* s) {
  const int n = s->dim();
  const int i = s->cloneStart();  // the new rows and columns go here
  const int tail = n - i;
  Eigen::MatrixXd P(n + 3, n + 3);
  P.topLeftCorner(i, i) = s->P.topLeftCorner(i, i);
  P.topRightCorner(i, tail) = s->P.topRightCorner(i, tail);
  P.bottomLeftCorner(tail, i) = s->P.bottomLeftCorner(tail, i);
  P.bottomRightCorner(tail, tail) = s->P.bottomRightCorner(tail, tail);
  P.block(i, 0, 3, i) = P_lx.leftCols(i);
  P.block(i, i + 3, 3, tail) = P_lx.rightCols(tail);
  P.block(0, i, i, 3) = P_lx.leftCols(i).transpose();
  P.block(i + 3, i, tail, 3) = P_lx.rightCols(tail).transpose();
  P.block<3, 3>(i, i) = 0.5 * (P_ll + P_ll.transpose());
  s->P = std::move(P);
  s->landmarks.push_back(l);
}

}  // namespace mono_msckf
