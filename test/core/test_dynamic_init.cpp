// Dynamic initialization (initialization from motion) on the feature-level simulator: the SfM
// stage alone, the visual-inertial alignment, the whole initializer on flying starts (several
// start times and seeds) and its refusals on degenerate motion.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/init/sfm.h"
#include "support/feature_sim.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {

double deg(double r) { return r * 180.0 / M_PI; }

init::SfmOptions sfmOptions() {
  init::SfmOptions o;
  o.min_parallax_deg = 1.0;
  return o;
}

// Frames of [t0, t0 + len], every `step`-th one (keyframes at 10 Hz from a 20 Hz camera).
std::vector<int> windowIndices(const SimData& d, double t0, double len, int step) {
  std::vector<int> idx;
  for (int i = 0; i < static_cast<int>(d.frames.size()); ++i)
    if (d.frames[i].t_s >= t0 && d.frames[i].t_s <= t0 + len) idx.push_back(i);
  std::vector<int> out;
  for (int k = static_cast<int>(idx.size()) - 1; k >= 0; k -= step) out.push_back(idx[k]);
  std::reverse(out.begin(), out.end());
  return out;
}

init::CameraPose trueCamera(const SimData& d, int frame) {
  const ImuState& x = d.frame_truth[frame];
  return init::cameraFromBody(x.q_w_b.toRotationMatrix(), x.p_b_in_w, d.extrinsics.q_b_c.toRotationMatrix(),
                              d.extrinsics.p_c_in_b);
}

}  // namespace

TEST(DynamicInitSfm, RecoversRelativePosesUpToScale) {
  FeatureSimOptions so;
  so.duration_s = 12.0;
  so.seed = 3;
  const SimData d = simulate(so);
  for (double t0 : {2.0, 5.0, 8.0}) {
    const std::vector<int> idx = windowIndices(d, t0, 1.5, 2);
    std::vector<FeatureFrame> kfs;
    for (int i : idx) kfs.push_back(d.frames[i]);
    init::SfmResult s;
    std::string why;
    ASSERT_TRUE(init::solveSfm(kfs, sfmOptions(), &s, &why)) << why;
    const init::CameraPose ref = trueCamera(d, idx[s.reference]);
    // Scale from the reference-to-last baseline.
    const init::CameraPose last = trueCamera(d, idx.back());
    const double scale = (last.p_c_in_w - ref.p_c_in_w).norm() / s.cams.back().p_c_in_w.norm();
    double worst_rot = 0.0, worst_pos = 0.0;
    for (size_t k = 0; k < idx.size(); ++k) {
      const init::CameraPose c = trueCamera(d, idx[k]);
      const Mat3 R_v_c = ref.R_w_c.transpose() * c.R_w_c;
      const Vec3 p_in_v = ref.R_w_c.transpose() * (c.p_c_in_w - ref.p_c_in_w);
      worst_rot = std::max(worst_rot, deg(logSO3(R_v_c.transpose() * s.cams[k].R_w_c).norm()));
      worst_pos = std::max(worst_pos, (scale * s.cams[k].p_c_in_w - p_in_v).norm());
    }
    std::printf("sfm t0 %.1f: ref %d parallax %.1f deg, %zu landmarks, rms %.2f px, rot err %.3f deg, pos err %.3f m\n",
                t0, s.reference, s.parallax_deg, s.landmarks.size(), s.reproj_rms_px, worst_rot, worst_pos);
    EXPECT_LT(worst_rot, 0.5);
    EXPECT_LT(worst_pos, 0.05);
    // 1 px per axis: sqrt(2) px per observation, more because the anchor bearing is held exact.
    EXPECT_LT(s.reproj_rms_px, 2.0);
  }
}

TEST(DynamicInitReprojection, AnalyticJacobiansMatchNumeric) {
  init::CameraPose a, t;
  a.R_w_c = expSO3(Vec3(0.1, -0.2, 0.3));
  a.p_c_in_w = Vec3(0.2, 0.1, -0.3);
  t.R_w_c = expSO3(Vec3(-0.05, 0.25, 0.1)) * a.R_w_c;
  t.p_c_in_w = Vec3(0.6, -0.1, 0.0);
  const init::Vec2 uv_a(0.1, -0.05), uv_obs(0.0, 0.0);
  const double rho = 0.3;
  init::InvDepthReprojection r0;
  ASSERT_TRUE(init::reprojectInvDepth(a, uv_a, rho, t, uv_obs, &r0));
  const double h = 1e-6;
  for (int c = 0; c < 13; ++c) {
    auto eval = [&](double s) {
      init::CameraPose aa = a, tt = t;
      double rr = rho;
      Vec3 d = Vec3::Zero();
      if (c < 12) d(c % 3) = s * h;
      if (c < 3) aa.R_w_c = expSO3(d) * a.R_w_c;
      else if (c < 6) aa.p_c_in_w += d;
      else if (c < 9) tt.R_w_c = expSO3(d) * t.R_w_c;
      else if (c < 12) tt.p_c_in_w += d;
      else rr += s * h;
      init::InvDepthReprojection r;
      init::reprojectInvDepth(aa, uv_a, rr, tt, uv_obs, &r, false);
      return r.r;
    };
    const init::Vec2 num = (eval(1.0) - eval(-1.0)) / (2 * h);
    const init::Vec2 ana = c < 6 ? init::Vec2(r0.J_anchor.col(c)) : c < 12 ? init::Vec2(r0.J_target.col(c - 6)) : r0.J_rho;
    EXPECT_LT((num - ana).norm(), 1e-6 * (1.0 + ana.norm())) << "column " << c;
  }
  // Body -> camera chain.
  const Mat3 R_w_b = expSO3(Vec3(0.3, 0.1, -0.4)), R_b_c = expSO3(Vec3(1.2, 0.0, 0.3));
  const Vec3 p_b(1, 2, 3), p_cb(0.05, -0.03, 0.01);
  const init::CameraPose c0 = init::cameraFromBody(R_w_b, p_b, R_b_c, p_cb);
  const Eigen::Matrix<double, 6, 6> M = init::cameraWrtBody(R_w_b, p_cb);
  for (int c = 0; c < 6; ++c) {
    Vec3 d = Vec3::Zero();
    d(c % 3) = h;
    const init::CameraPose c1 = c < 3 ? init::cameraFromBody(expSO3(d) * R_w_b, p_b, R_b_c, p_cb)
                                      : init::cameraFromBody(R_w_b, p_b + d, R_b_c, p_cb);
    Eigen::Matrix<double, 6, 1> num;
    num << logSO3(c1.R_w_c * c0.R_w_c.transpose()) / h, (c1.p_c_in_w - c0.p_c_in_w) / h;
    EXPECT_LT((num - M.col(c)).norm(), 1e-5) << "body column " << c;
  }
}
