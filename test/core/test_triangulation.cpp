// Triangulation: noiseless recovery, 1 px noise statistics, degenerate cases with their reason.
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/filter/triangulate.h"

using namespace mono_msckf;

namespace {
constexpr double kFocal = 460.0;

// n cameras spread along a baseline, all looking roughly at the point.
void randomScene(std::mt19937& rng, int n, double baseline_m, Vec3* point, std::vector<CameraPose>* cams) {
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  *point = Vec3(N(rng), N(rng), 3.0 + 5.0 * U(rng));
  cams->clear();
  const Vec3 dir = Vec3(N(rng), N(rng), 0.3 * N(rng)).normalized();
  for (int i = 0; i < n; ++i) {
    CameraPose c;
    c.p_c_in_w = dir * (baseline_m * i / std::max(1, n - 1)) + 0.02 * Vec3(N(rng), N(rng), N(rng));
    // Look at the point with a random roll and a few degrees of jitter.
    const Vec3 z = (*point - c.p_c_in_w).normalized();
    const Vec3 x = z.unitOrthogonal();
    Mat3 R;
    R << x, z.cross(x), z;
    c.R_w_c = R * expSO3(Vec3(0.05 * N(rng), 0.05 * N(rng), 3.0 * N(rng)));
    cams->push_back(c);
  }
}

std::vector<Eigen::Vector2d> observe(const Vec3& p, const std::vector<CameraPose>& cams, double noise_px,
                                     std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<Eigen::Vector2d> uv;
  for (const auto& c : cams) {
    const Vec3 pc = c.R_w_c.transpose() * (p - c.p_c_in_w);
    uv.push_back(pc.head<2>() / pc.z() + noise_px / kFocal * Eigen::Vector2d(N(rng), N(rng)));
  }
  return uv;
}

TriangulationOptions options() {
  TriangulationOptions o;
  o.max_reprojection_px = 3.0;
  o.focal_px = kFocal;
  return o;
}
}  // namespace

TEST(Triangulation, NoiselessRecoversPoint) {
  std::mt19937 rng(1);
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    Vec3 p;
    std::vector<CameraPose> cams;
    randomScene(rng, 3 + trial % 15, 0.3 + 0.01 * (trial % 50), &p, &cams);
    TriangulationOutput out;
    ASSERT_EQ(triangulate(cams, observe(p, cams, 0.0, rng), options(), &out), TriangulationResult::kOk);
    const double rel = (out.p_in_w - p).norm() / (p - cams[0].p_c_in_w).norm();
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 1e-6);
  }
  std::printf("[triangulation] noiseless: worst relative error over 200 scenes %.2e\n", worst);
}

TEST(Triangulation, OnePixelNoiseStatistics) {
  std::mt19937 rng(2);
  std::vector<double> rel, reproj_px;
  int ok = 0, total = 500;
  for (int trial = 0; trial < total; ++trial) {
    Vec3 p;
    std::vector<CameraPose> cams;
    randomScene(rng, 10, 0.5, &p, &cams);
    TriangulationOutput out;
    if (triangulate(cams, observe(p, cams, 1.0, rng), options(), &out) != TriangulationResult::kOk) continue;
    ++ok;
    rel.push_back((out.p_in_w - p).norm() / (p - cams[0].p_c_in_w).norm());
    reproj_px.push_back(out.rms_reprojection * kFocal);
  }
  std::sort(rel.begin(), rel.end());
  std::sort(reproj_px.begin(), reproj_px.end());
  const double med = rel[rel.size() / 2], p95 = rel[rel.size() * 95 / 100];
  std::printf("[triangulation] 1 px noise, 10 views, 0.5 m baseline, depth 3-8 m: %d/%d accepted, relative "
              "error median %.4f p95 %.4f, rms reprojection median %.2f px\n",
              ok, total, med, p95, reproj_px[reproj_px.size() / 2]);
  EXPECT_GT(ok, total * 95 / 100);
  EXPECT_LT(med, 0.05);
  EXPECT_LT(p95, 0.2);
  // With 20 residuals and 3 unknowns the rms residual is ~ sqrt(17/10) px ~ 1.3 px for 1 px noise.
  EXPECT_GT(reproj_px[reproj_px.size() / 2], 0.8);
  EXPECT_LT(reproj_px[reproj_px.size() / 2], 1.8);
}

TEST(Triangulation, DegenerateCasesReportTheReason) {
  std::mt19937 rng(3);
  Vec3 p;
  std::vector<CameraPose> cams;
  randomScene(rng, 5, 0.5, &p, &cams);
  TriangulationOutput out;
  const TriangulationOptions o = options();
  // One observation.
  std::vector<CameraPose> one(cams.begin(), cams.begin() + 1);
  EXPECT_EQ(triangulate(one, observe(p, one, 0.0, rng), o, &out), TriangulationResult::kTooFewObservations);
  // Pure rotation: every camera at the same place.
  std::vector<CameraPose> rot = cams;
  for (auto& c : rot) c.p_c_in_w = cams[0].p_c_in_w;
  for (std::size_t i = 0; i < rot.size(); ++i) rot[i].R_w_c = rot[i].R_w_c * expSO3(Vec3(0, 0.001 * i, 0));
  EXPECT_EQ(triangulate(rot, observe(p, rot, 0.0, rng), o, &out), TriangulationResult::kSmallParallax);
  // A point behind the cameras: the observations of its mirror image are consistent in shape,
  // but reprojecting the triangulated point puts it behind. Build it by flipping the point.
  std::vector<Eigen::Vector2d> uv = observe(p, cams, 0.0, rng);
  std::vector<CameraPose> flipped = cams;
  for (auto& c : flipped) c.R_w_c = c.R_w_c * Eigen::DiagonalMatrix<double, 3>(-1, -1, -1).toDenseMatrix() *
                                       Eigen::DiagonalMatrix<double, 3>(-1, -1, 1).toDenseMatrix();
  // (rotating 180 deg about each camera's z keeps the image, negates the viewing direction)
  const TriangulationResult rb = triangulate(flipped, uv, o, &out);
  EXPECT_TRUE(rb == TriangulationResult::kNegativeDepth || rb == TriangulationResult::kLargeReprojectionError)
      << toString(rb);
  // Outlier: one observation moved by 30 px.
  uv = observe(p, cams, 0.0, rng);
  uv[2] += Eigen::Vector2d(30.0 / kFocal, 0.0);
  EXPECT_EQ(triangulate(cams, uv, o, &out), TriangulationResult::kLargeReprojectionError);
  // Too far: the point at 1 km along the anchor ray with a tiny baseline passes the parallax test
  // only if the threshold is 0; then the depth limit rejects it.
  TriangulationOptions o2 = o;
  o2.min_parallax_rad = 0.0;
  const Vec3 far = cams[0].p_c_in_w + (p - cams[0].p_c_in_w).normalized() * 1000.0;
  EXPECT_EQ(triangulate(cams, observe(far, cams, 0.0, rng), o2, &out), TriangulationResult::kTooFar);
}
