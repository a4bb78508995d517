// RANSAC on tracked pairs: gyro-compensated two-point RANSAC against essential-matrix (5-point) RANSAC
// on synthetic two-view scenes with the EuRoC camera, 0.3 px noise and 15% gross outliers (3-30 px).
// The measurement that picked the default (printed; the README quotes it).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "mono_msckf/core/frontend/outliers.h"

using namespace mono_msckf;

namespace {

constexpr double kFocal = 458.0;

struct Scene {
  std::vector<Eigen::Vector2d> x_prev, x_cur;
  std::vector<bool> outlier;
  Mat3 R_true = Mat3::Identity();
};

// R_cprev_ccur from `rot_deg`, translation of `trans_m` (prev frame), points at 2-10 m.
Scene makeScene(int n, double rot_deg, double trans_m, double outlier_share, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(2.0, 10.0), shift(3.0, 30.0), ang(0, 2 * M_PI);
  std::normal_distribution<double> noise(0.0, 0.3 / kFocal);
  Scene s;
  s.R_true = expSO3(Vec3(u(*rng), u(*rng), u(*rng)).normalized() * rot_deg * M_PI / 180.0);
  const Vec3 t = Vec3(u(*rng), u(*rng), 0.5 * u(*rng)).normalized() * trans_m;
  while (static_cast<int>(s.x_prev.size()) < n) {
    const double z = depth(*rng);
    const Vec3 P0(u(*rng) * 0.7 * z, u(*rng) * 0.5 * z, z);
    const Vec3 P1 = s.R_true.transpose() * (P0 - t);
    if (P1.z() < 0.5) continue;
    Eigen::Vector2d x0 = P0.head<2>() / P0.z(), x1 = P1.head<2>() / P1.z();
    if (std::abs(x1.x()) > 0.8 || std::abs(x1.y()) > 0.55) continue;
    x0 += Eigen::Vector2d(noise(*rng), noise(*rng));
    x1 += Eigen::Vector2d(noise(*rng), noise(*rng));
    const bool out = u(*rng) * 0.5 + 0.5 < outlier_share;
    if (out) {
      const double l = shift(*rng) / kFocal, a = ang(*rng);
      x1 += Eigen::Vector2d(l * std::cos(a), l * std::sin(a));
    }
    s.x_prev.push_back(x0);
    s.x_cur.push_back(x1);
    s.outlier.push_back(out);
  }
  return s;
}

struct Score {
  double recall = 0, precision = 0, ms = 0;  // recall: outliers caught; precision: inliers kept
  int runs = 0;
};

void accumulate(const Scene& s, const std::vector<unsigned char>& in, double ms, Score* sc) {
  int out_total = 0, out_caught = 0, in_total = 0, in_kept = 0;
  for (std::size_t i = 0; i < s.outlier.size(); ++i) {
    if (s.outlier[i]) {
      ++out_total;
      out_caught += !in[i];
    } else {
      ++in_total;
      in_kept += in[i];
    }
  }
  sc->recall += out_total ? static_cast<double>(out_caught) / out_total : 1.0;
  sc->precision += static_cast<double>(in_kept) / in_total;
  sc->ms += ms;
  ++sc->runs;
}

Score run(RansacMethod method, double rot_deg, double trans_m, double gyro_error_rad, int runs) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RansacOptions opt;
  opt.method = method;
  Score sc;
  for (int r = 0; r < runs; ++r) {
    const Scene s = makeScene(150, rot_deg, trans_m, 0.15, &rng);
    const Mat3 R_gyro = expSO3(Vec3(u(rng), u(rng), u(rng)).normalized() * gyro_error_rad) * s.R_true;
    std::vector<unsigned char> in;
    const auto t0 = std::chrono::steady_clock::now();
    rejectOutliers(s.x_prev, s.x_cur, R_gyro, kFocal, opt, &in);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    accumulate(s, in, ms, &sc);
  }
  sc.recall /= sc.runs;
  sc.precision /= sc.runs;
  sc.ms /= sc.runs;
  return sc;
}

}  // namespace

TEST(Ransac, TwoPointAgainstEssentialOnSyntheticScenes) {
  // ess_recall / ess_precision: the essential-matrix option as measured here (40 scenes per case);
  // its bounds sit 5 points below, so that a regression of the option fails.
  struct Case {
    const char* name;
    double rot_deg, trans_m, gyro_err_rad;
    double ess_recall, ess_precision;
  };
  const Case cases[] = {{"moving, exact gyro", 2.0, 0.10, 0.0, 0.900, 0.953},
                        {"moving, gyro off by 0.2 deg", 2.0, 0.10, 0.2 * M_PI / 180.0, 0.900, 0.953},
                        {"slow, 2 cm", 1.0, 0.02, 0.0, 0.877, 0.970},
                        {"pure rotation (hover)", 2.0, 0.0, 0.0, 0.841, 0.997},
                        {"pure rotation, gyro off 0.2 deg", 2.0, 0.0, 0.2 * M_PI / 180.0, 0.841, 0.997}};
  for (const Case& c : cases) {
    const Score two = run(RansacMethod::kTwoPoint, c.rot_deg, c.trans_m, c.gyro_err_rad, 40);
    const Score ess = run(RansacMethod::kEssential, c.rot_deg, c.trans_m, c.gyro_err_rad, 40);
    std::printf("[measured] %-32s two-point: outliers caught %5.1f%%, inliers kept %5.1f%%, %.3f ms | essential: "
                "%5.1f%%, %5.1f%%, %.3f ms\n",
                c.name, 100 * two.recall, 100 * two.precision, two.ms, 100 * ess.recall, 100 * ess.precision, ess.ms);
    EXPECT_GT(two.recall, 0.88) << c.name;
    EXPECT_GT(two.precision, 0.9) << c.name;
    EXPECT_GT(ess.recall, c.ess_recall - 0.05) << c.name;
    EXPECT_GT(ess.precision, c.ess_precision - 0.05) << c.name;
    // The reason for the default: two-point catches at least as many outliers in every case.
    EXPECT_GE(two.recall, ess.recall) << c.name;
  }
}

TEST(Ransac, FewPairsAndNoneKeepEverything) {
  std::vector<Eigen::Vector2d> a(5, Eigen::Vector2d(0.1, 0.1)), b(5, Eigen::Vector2d(0.3, -0.2));
  std::vector<unsigned char> in;
  RansacOptions opt;
  EXPECT_EQ(opt.validate(), "");
  rejectOutliers(a, b, Mat3::Identity(), kFocal, opt, &in);
  EXPECT_EQ(in, std::vector<unsigned char>(5, 1));
  opt.method = RansacMethod::kNone;
  std::mt19937 rng(1);
  const Scene s = makeScene(100, 1.0, 0.1, 0.3, &rng);
  rejectOutliers(s.x_prev, s.x_cur, s.R_true, kFocal, opt, &in);
  EXPECT_EQ(in, std::vector<unsigned char>(100, 1));
  opt.threshold_px = 0.0;
  EXPECT_NE(opt.validate(), "");
}
