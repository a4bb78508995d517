// Wall time of DynamicInitializer::tryInitialize on simulated flying starts (1.5 s windows,
// 150 features per frame, 10 Hz keyframes): median and max.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "bench_timer.h"
#include "mono_msckf/core/imu/imu_buffer.h"
#include "mono_msckf/core/init/dynamic_init.h"
#include "support/feature_sim.h"

using namespace mono_msckf;

int main() {
  std::vector<double> ms, sfm_ms, align_ms, window_ms, landmarks, window_it, ba_it;
  int ok = 0;
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    test::FeatureSimOptions so;
    so.duration_s = 22.0;
    so.seed = seed;
    so.trajectory.amplitude_m = Vec3(1.0, 0.8, 0.4);
    so.trajectory.omega_rad_s = Vec3(1.2, 1.5, 1.8);
    const test::SimData d = test::simulate(so);
    ImuBuffer imu(200000);
    for (const ImuSample& s : d.imu) imu.push(s);
    const DynamicInitOptions opt;
    const DynamicInitializer init(opt, d.extrinsics);
    for (double t_end = 3.0; t_end < 21.0; t_end += 1.5) {
      std::vector<FeatureFrame> window;
      for (const FeatureFrame& f : d.frames)
        if (f.t_s <= t_end && f.t_s >= t_end - opt.window_duration_s - 0.1) window.push_back(f);
      DynamicInitResult r;
      std::string why;
      const double t0 = bench::nowUs();
      ok += init.tryInitialize(window, imu, &r, &why) ? 1 : 0;
      ms.push_back((bench::nowUs() - t0) / 1000.0);
      if (r.window_ms <= 0.0) continue;  // refused before the last stage: stage rows only for full runs
      sfm_ms.push_back(r.sfm_ms);
      align_ms.push_back(r.alignment_ms);
      window_ms.push_back(r.window_ms);
      landmarks.push_back(r.landmarks);
      window_it.push_back(r.optimizer_iterations);
      ba_it.push_back(r.sfm_ba_iterations);
    }
  }
  std::printf("dynamic init: %d/%zu initialized\n", ok, ms.size());
  bench::printRow("tryInitialize", ms, "ms");
  std::printf("%-40s max    %9.3f ms\n", "tryInitialize", *std::max_element(ms.begin(), ms.end()));
  bench::printRow("  sfm (pair, PnP, bundle adjustment)", sfm_ms, "ms");
  bench::printRow("  alignment (preint, bias, scale)", align_ms, "ms");
  bench::printRow("  window optimization + covariance", window_ms, "ms");
  bench::printRow("  landmarks", landmarks, "");
  bench::printRow("  bundle adjustment iterations", ba_it, "");
  bench::printRow("  window iterations", window_it, "");
  return 0;
}
