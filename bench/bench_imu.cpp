// IMU propagation step (nominal state + Phi + Q + covariance with the clone window): median and
// p95 per step for 0, 10 and 20 clones. Run: build/.../bench/bench_imu [steps]
#include <cstdlib>
#include <vector>

#include "bench_timer.h"
#include "mono_msckf/core/imu/propagator.h"
#include "support/analytic_trajectory.h"

using namespace mono_msckf;

int main(int argc, char** argv) {
  const int steps = argc > 1 ? std::atoi(argv[1]) : 20000;
  const auto traj = testing_support::AnalyticTrajectory::lively();
  std::vector<ImuSample> imu;
  for (int k = 0; k <= steps; ++k) imu.push_back(traj.imu(k * 0.005));
  std::printf("IMU propagation step: state + Phi (closed form) + Q + covariance, %d steps\n", steps);
  for (int clones : {0, 10, 20, 30}) {
    const ImuPropagator prop{PropagatorOptions()};
    const int n = kImuErrorDim + 6 + 6 * clones;  // IMU + extrinsics + clones
    Eigen::MatrixXd P = Eigen::MatrixXd::Identity(n, n) * 1e-4;
    ImuState s = traj.state(0.0);
    std::vector<double> total_us, state_us, cov_us;
    total_us.reserve(steps);
    for (int k = 0; k < steps; ++k) {
      Mat15 Phi, Q;
      const double t0 = bench::nowUs();
      prop.propagate(imu[k], imu[k + 1], &s, &Phi, &Q);
      const double t1 = bench::nowUs();
      propagateCovariance(Phi, Q, &P);
      const double t2 = bench::nowUs();
      state_us.push_back(t1 - t0);
      cov_us.push_back(t2 - t1);
      total_us.push_back(t2 - t0);
    }
    std::printf("-- %d clones (state dim %d)\n", clones, n);
    bench::printRow("  state + Phi + Q", state_us, "us");
    bench::printRow("  covariance", cov_us, "us");
    bench::printRow("  whole step", total_us, "us");
    if (!P.allFinite()) return 1;
  }
  return 0;
}
