// Back-end timing per frame on the feature-level simulation: propagation, augmentation,
// triangulation, update (Jacobians, nullspace, gate, QR, EKF), pruning; windows 10/20/30 with
// 150 features per frame. Also times dense Householder vs SPQR compression over stack sizes
// (the kAuto switch point).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include "mono_msckf/core/filter/update.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {
struct Stat {
  double median, p95;
};
Stat stat(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 95 / 100)]};
}

void benchQr() {
  std::printf("\nQR compression of a stacked MSCKF system (block-sparse like the filter's), ms median of 20:\n");
  std::printf("%8s %8s %10s %10s\n", "rows", "cols", "dense", "SPQR");
  std::mt19937 rng(1);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int cols : {66, 126, 186}) {
    for (int rows : {150, 300, 600, 1200, 2400}) {
      if (rows <= cols) continue;
      // Each feature: 2L-3 rows over 6 + 6L columns (extrinsics + L consecutive clones).
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(rows, cols);
      int r = 0;
      const int nclones = (cols - 6) / 6;
      while (r < rows) {
        const int L = std::min(nclones, 3 + static_cast<int>(rng() % (nclones - 2)));
        const int first = static_cast<int>(rng() % (nclones - L + 1));
        const int fr = std::min(2 * L - 3, rows - r);
        for (int i = 0; i < fr; ++i) {
          for (int c = 0; c < 6; ++c) H(r + i, c) = N(rng);
          for (int c = 6 + 6 * first; c < 6 + 6 * (first + L); ++c) H(r + i, c) = N(rng);
        }
        r += fr;
      }
      const Eigen::VectorXd rv = Eigen::VectorXd::Random(rows);
      std::vector<double> td, ts;
      Eigen::MatrixXd T;
      Eigen::VectorXd rc;
      for (int k = 0; k < 20; ++k) {
        auto t0 = std::chrono::steady_clock::now();
        compressDense(H, rv, &T, &rc);
        auto t1 = std::chrono::steady_clock::now();
        compressSparse(H, rv, &T, &rc);
        auto t2 = std::chrono::steady_clock::now();
        td.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        ts.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
      }
      std::printf("%8d %8d %10.3f %10.3f\n", rows, cols, stat(td).median, stat(ts).median);
    }
  }
}
}  // namespace

int main(int argc, char** argv) {
  const double duration = argc > 1 ? std::atof(argv[1]) : 30.0;
  const int cap = argc > 2 ? std::atoi(argv[2]) : EstimatorOptions().max_tracked_features_per_update;
  FeatureSimOptions so;
  so.duration_s = duration;
  so.features_per_frame = 150;
  so.seed = 3;
  const SimData d = simulate(so);
  std::printf("Back-end per-frame timing, feature-level simulation, %.0f s at 20 Hz, 150 features/frame, "
              "IMU 200 Hz, max_tracked_features_per_update %d (ms: median / p95)\n", duration, cap);
  std::printf("%6s %13s %13s %13s %13s %13s %13s %8s %9s\n", "window", "propagate", "augment", "triangulate",
              "update+QR", "prune", "TOTAL", "feat/upd", "rmsErr m");
  for (int window : {10, 20, 30}) {
    EstimatorOptions eo = defaultSimEstimatorOptions(so);
    eo.window.max_clones = window;
    eo.max_track_length = window;
    eo.max_tracked_features_per_update = cap;
    const SimRunResult r = runEstimatorOnSim(d, eo, 5, false);
    std::vector<double> p, a, t, u, pr, tot;
    for (std::size_t k = 20; k < r.timings.size(); ++k) {  // skip the window filling up
      p.push_back(r.timings[k].propagate_ms);
      a.push_back(r.timings[k].augment_ms);
      t.push_back(r.timings[k].triangulate_ms);
      u.push_back(r.timings[k].update_ms);
      pr.push_back(r.timings[k].prune_ms);
      tot.push_back(r.timings[k].total_ms);
    }
    auto pr2 = [](const Stat& s) { static char b[4][32]; static int i = 0; i = (i + 1) % 4; std::snprintf(b[i], 32, "%.3f/%.3f", s.median, s.p95); return b[i]; };
    std::printf("%6d %13s %13s %13s %13s", window, pr2(stat(p)), pr2(stat(a)), pr2(stat(t)), pr2(stat(u)));
    std::printf(" %13s %13s %8.1f %8.3f\n", pr2(stat(pr)), pr2(stat(tot)), r.mean_features_used, r.rms_pos_err_m);
  }
  benchQr();
  return 0;
}
