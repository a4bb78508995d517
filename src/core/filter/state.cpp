#include "mono_msckf/core/filter/state.h"

#include <algorithm>

namespace mono_msckf {

int FilterState::findClone(std::uint64_t id) const {
  auto it = std::lower_bound(clones.begin(), clones.end(), id,
                             [](const Clone& c, std::uint64_t v) { return c.id < v; });
  if (it == clones.end() || it->id != id) return -1;
  return static_cast<int>(it - clones.begin());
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
  for (std::size_t k = 0; k < s->clones.size(); ++k) {
    const int i = s->cloneIndex(static_cast<int>(k));
    s->clones[k].q_w_b = correctLeft(s->clones[k].q_w_b, dx.segment<3>(i));
    s->clones[k].p_b_in_w += dx.segment<3>(i + 3);
  }
}

void removeClone(int k, FilterState* s) {
  const int n = s->dim();
  const int i = s->cloneIndex(k);
  const int tail = n - i - 6;
  // Shift the trailing rows/cols up/left by 6 in place, then shrink.
  if (tail > 0) {
    s->P.block(i, 0, tail, n) = s->P.block(i + 6, 0, tail, n).eval();
    s->P.block(0, i, n, tail) = s->P.block(0, i + 6, n, tail).eval();
  }
  s->P.conservativeResize(n - 6, n - 6);
  s->clones.erase(s->clones.begin() + k);
}

}  // namespace mono_msckf
