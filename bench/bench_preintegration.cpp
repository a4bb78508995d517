// IMU pre-integration: median and p95 of one addSample (mean, bias Jacobians, 9x9 covariance),
// of a 0.1 s window from the buffer (one camera frame interval at 10 Hz keyframes), and of its
// re-integration. Run: build/.../bench/bench_preintegration [windows]
#include <cstdlib>
#include <vector>

#include "bench_timer.h"
#include "mono_msckf/core/imu/preintegration.h"
#include "support/analytic_trajectory.h"

using namespace mono_msckf;

int main(int argc, char** argv) {
  const int windows = argc > 1 ? std::atoi(argv[1]) : 2000;
  const double rate_hz = 200.0, window_s = 0.1;
  const auto traj = testing_support::AnalyticTrajectory::lively();
  const int total = static_cast<int>(windows * window_s * rate_hz);
  ImuBuffer buffer(static_cast<std::size_t>(total) + 2);
  std::vector<ImuSample> imu;
  for (int k = 0; k <= total; ++k) {
    imu.push_back(traj.imu(k / rate_hz));
    buffer.push(imu.back());
  }
  const ImuNoise noise;
  const Vec3 bg(0.01, -0.02, 0.005), ba(0.1, -0.05, 0.08);
  std::printf("IMU pre-integration at %.0f Hz: %d samples, %d windows of %.2f s\n", rate_hz, total, windows, window_s);

  std::vector<double> sample_us;
  sample_us.reserve(imu.size());
  ImuPreintegration pre(noise, bg, ba);
  for (const ImuSample& s : imu) {
    const double t0 = bench::nowUs();
    pre.addSample(s);
    sample_us.push_back(bench::nowUs() - t0);
  }
  bench::printRow("addSample", sample_us, "us");

  std::vector<double> window_us, repro_us;
  double checksum = 0.0;
  for (int w = 0; w + 1 < windows; ++w) {
    ImuPreintegration win(noise, bg, ba);
    const double t0 = bench::nowUs();
    if (!ImuPreintegration::fromBuffer(buffer, w * window_s + 0.0013, (w + 1) * window_s + 0.0013, noise, bg, ba,
                                       &win))
      return 1;
    const double t1 = bench::nowUs();
    win.repropagate(bg * 1.1, ba * 0.9);
    const double t2 = bench::nowUs();
    window_us.push_back(t1 - t0);
    repro_us.push_back(t2 - t1);
    checksum += win.dp().norm();
  }
  bench::printRow("fromBuffer 0.1 s window", window_us, "us");
  bench::printRow("repropagate 0.1 s window", repro_us, "us");
  return checksum > 0.0 ? 0 : 1;
}
