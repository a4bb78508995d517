// Front-end per-stage timings on the real EuRoC frames (752x480): median and p95 per frame for
// 150 and 300 features, with and without the anchor refinement (track (KLT) includes it). Two sequences:
//  * real: the 95 real frames of V1_01_easy with the real gyro (a static scene: after the first frame
//    detection rarely runs, the common case of a slowly moving camera);
//  * moving: the same real frames, each warped by a camera rotation that turns 3 deg/frame about a
//    slowly changing axis, with the matching synthetic gyro (features leave the view, the grid is
//    refilled every frame: the expensive case).
// Usage: bench_frontend [passes=3] [opencv_threads=0 (OpenCV's default)]
#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "mono_msckf/core/frontend/frontend.h"
#include "support/frontend_test_data.h"

using namespace mono_msckf;

namespace {

// CPU time of the calling thread, ms: with OpenCV on one thread, the cost of a frame without the
// time other processes on the machine took from it.
double threadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Series {
  std::vector<double> detect, track, ransac, orb, total, cpu;
  std::vector<double> features;
  void add(const FeatureFrame& f, double cpu_ms) {
    cpu.push_back(cpu_ms);
    detect.push_back(f.timings.detect_ms);
    track.push_back(f.timings.track_ms);
    ransac.push_back(f.timings.ransac_ms);
    orb.push_back(f.timings.orb_gate_ms);
    total.push_back(f.timings.total_ms);
    features.push_back(static_cast<double>(f.features.size()));
  }
};

void printRow(const char* seq, int n, bool anchor, const Series& s) {
  auto q = [](const std::vector<double>& v, double p) { return test::percentile(v, p); };
  std::printf("| %-6s | %3d | %-6s | %5.1f | %5.2f / %5.2f | %5.2f / %5.2f | %5.2f / %5.2f | %5.2f / %5.2f | %5.2f / %5.2f | %5.2f / %5.2f |\n",
              seq, n, anchor ? "on" : "off", q(s.features, 0.5), q(s.detect, 0.5), q(s.detect, 0.95), q(s.track, 0.5), q(s.track, 0.95),
              q(s.ransac, 0.5), q(s.ransac, 0.95), q(s.orb, 0.5), q(s.orb, 0.95), q(s.total, 0.5), q(s.total, 0.95),
              q(s.cpu, 0.5), q(s.cpu, 0.95));
}

}  // namespace

int main(int argc, char** argv) {
  const int passes = argc > 1 ? std::max(1, std::atoi(argv[1])) : 3;
  if (argc > 2 && std::atoi(argv[2]) > 0) cv::setNumThreads(std::atoi(argv[2]));
  const test::EurocFrames frames = test::loadEurocFrames();
  if (frames.images.size() < 10) {
    std::fprintf(stderr, "cannot read the EuRoC frames under %s\n", test::eurocMavDir().c_str());
    return 1;
  }
  const CameraCalibration calib = test::eurocCalibration();
  const CameraModel cam = calib.cameraModel();
  const std::vector<ImuSample> imu = test::loadEurocImu(frames.t_s.front() - 0.1, frames.t_s.back() + 0.1);

  // The moving sequence (built once; warping is not timed).
  const int n_moving = std::min<int>(60, static_cast<int>(frames.images.size()));
  const double dt = 0.05;
  std::vector<cv::Mat> moving;
  std::vector<Mat3> R_0k;
  Mat3 R = Mat3::Identity();
  std::vector<Vec3> omega_c;  // per frame, rad/s in the camera frame
  for (int k = 0; k < n_moving; ++k) {
    const double a = 0.15 * k;
    const Vec3 w = Vec3(0.4 * std::sin(a), 1.0, 0.3 * std::cos(a)).normalized() * (3.0 * M_PI / 180.0) / dt;
    omega_c.push_back(w);
    R_0k.push_back(R);
    moving.push_back(k == 0 ? frames.images[0] : test::warpByRotation(frames.images[k], cam, R, 1.0, 77 + k));
    R = R * expSO3(w * dt);
  }
  const Mat3 R_b_c = calib.extrinsics.q_b_c.toRotationMatrix();

  std::printf("front-end per-frame timings, ms (median / p95), %d passes, 752x480, OpenCV threads %d\n\n", passes,
              cv::getNumThreads());
  std::printf("| seq    | max | anchor | feats | detect        | track (KLT)   | RANSAC        | ORB gate      | total (wall)  | total (CPU)   |\n");
  std::printf("|--------|-----|--------|-------|---------------|---------------|---------------|---------------|---------------|---------------|\n");
  for (int nfeat : {150, 300}) {
    for (bool anchor : {false, true}) {
      FrontendOptions opt;
      opt.detector.max_features = nfeat;
      opt.anchor.enabled = anchor;
      Series real, mov;
      for (int p = 0; p < passes; ++p) {
        Frontend fe(cam, calib.extrinsics, opt);
        std::size_t next = 0;
        for (std::size_t k = 0; k < frames.images.size(); ++k) {
          while (next < imu.size() && imu[next].t_s <= frames.t_s[k] + 0.01) fe.addImu(imu[next++]);
          FeatureFrame out;
          std::string w;
          const double c0 = threadCpuMs();
          if (fe.process(frames.images[k], frames.t_s[k], &out, &w) && k > 0) real.add(out, threadCpuMs() - c0);
        }
        Frontend fm(cam, calib.extrinsics, opt);
        const double t0 = 1000.0;
        for (int k = 0; k < n_moving; ++k) {
          // Gyro over [t_{k-1}, t_k]: the rate that produced frame k from frame k-1.
          if (k > 0) {
            for (int i = 0; i <= 10; ++i) {
              ImuSample s;
              s.t_s = t0 + (k - 1) * dt + i * 0.005;
              if (k > 1 && i == 0) continue;  // shared with the previous interval
              s.gyro_rad_s = R_b_c * omega_c[static_cast<std::size_t>(k - 1)];
              fm.addImu(s);
            }
          }
          FeatureFrame out;
          std::string w;
          const double c0 = threadCpuMs();
          if (fm.process(moving[static_cast<std::size_t>(k)], t0 + k * dt, &out, &w) && k > 0) mov.add(out, threadCpuMs() - c0);
        }
      }
      printRow("real", nfeat, anchor, real);
      printRow("moving", nfeat, anchor, mov);
    }
  }
  std::printf("\ntargets: total <= 6 ms median at 150 features, ORB gate <= 0.5 ms. 'total (CPU)' is the CPU time of\n"
              "the calling thread (equal to the work done when OpenCV runs on one thread, argument 2 = 1).\n");
  return 0;
}
