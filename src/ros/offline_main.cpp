// Offline runner: a bag or an EuRoC ASL folder in, trajectory + per-frame timing out, as fast as the
// CPU allows, no roscore. Runs the same Frontend and Estimator as the nodelets, fed in time order:
// before an image at t, every IMU sample up to t and the first one after it (so the IMU covers t,
// exactly the condition the nodelets wait for).
//
// Usage: offline --input BAG_OR_ASL_DIR --out DIR [--config YAML] [--image-topic T] [--imu-topic T]
//                [--no-asl-calibration] [--max-frames N] [--quiet]
// The summary goes to stdout; its last line is REALTIME_FACTOR=<value>.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "mono_msckf/core/config/pipeline_config.h"
#include "mono_msckf/ros/sequence_reader.h"
#include "mono_msckf/ros/trajectory_writer.h"

#ifndef MONO_MSCKF_DEFAULT_CONFIG
#define MONO_MSCKF_DEFAULT_CONFIG "config/euroc.yaml"
#endif

using namespace mono_msckf;
using Clock = std::chrono::steady_clock;

namespace {

struct Args {
  std::string input, out, config = MONO_MSCKF_DEFAULT_CONFIG;
  std::string image_topic = "/cam0/image_raw", imu_topic = "/imu0";
  bool asl_calibration = true, quiet = false;
  long max_frames = -1;
};

int usage(const char* msg) {
  if (msg) std::fprintf(stderr, "offline: %s\n", msg);
  std::fprintf(stderr,
               "usage: offline --input BAG_OR_ASL_DIR --out DIR [--config YAML] [--image-topic T] [--imu-topic T]\n"
               "               [--no-asl-calibration] [--max-frames N] [--quiet]\n"
               "  writes DIR/trajectory.tum, DIR/trajectory.csv (EuRoC layout), DIR/timing.csv;\n"
               "  the last line printed is REALTIME_FACTOR=<data duration / wall time>.\n");
  return 2;
}

bool parseArgs(int argc, char** argv, Args* a, int* rc) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (k == "--input" && value(&a->input)) continue;
    if (k == "--out" && value(&a->out)) continue;
    if (k == "--config" && value(&a->config)) continue;
    if (k == "--image-topic" && value(&a->image_topic)) continue;
    if (k == "--imu-topic" && value(&a->imu_topic)) continue;
    if (k == "--max-frames" && value(&v)) {
      a->max_frames = std::atol(v.c_str());
      continue;
    }
    if (k == "--no-asl-calibration") {
      a->asl_calibration = false;
      continue;
    }
    if (k == "--quiet") {
      a->quiet = true;
      continue;
    }
    if (k == "-h" || k == "--help") {
      *rc = usage(nullptr);
      return false;
    }
    *rc = usage(("unknown or incomplete option " + k).c_str());
    return false;
  }
  if (a->input.empty() || a->out.empty()) {
    *rc = usage("--input and --out are required");
    return false;
  }
  return true;
}

bool makeDirs(const std::string& path) {
  std::string cur;
  std::stringstream ss(path);
  std::string part;
  if (!path.empty() && path[0] == '/') cur = "/";
  while (std::getline(ss, part, '/')) {
    if (part.empty()) continue;
    cur += part + "/";
    if (::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) return false;
  }
  return true;
}

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double idx = p * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(idx);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

class Progress {
 public:
  Progress(std::size_t total, bool enabled) : total_(total), enabled_(enabled && total > 0) {}
  void update(std::size_t done, double data_s, double wall_s) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (done != total_ && std::chrono::duration<double>(now - last_).count() < 0.25) return;
    last_ = now;
    const int width = 30;
    const int filled = static_cast<int>(width * done / total_);
    std::fprintf(stderr, "\r[%s%s] %3d%% %zu/%zu frames  %.1fx real time ", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), static_cast<int>(100 * done / total_), done, total_,
                 wall_s > 0 ? data_s / wall_s : 0.0);
    if (done == total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  std::size_t total_;
  bool enabled_;
  Clock::time_point last_ = Clock::now() - std::chrono::seconds(1);
};

// Decodes images on a second thread, a few frames ahead: PNG decoding of an ASL folder costs about
// as much as the front-end, and the runner should measure the pipeline, not the PNG library.
class Prefetcher {
 public:
  struct Item {
    double t_s = 0.0;
    cv::Mat gray;
    std::string warning;
  };
  Prefetcher(SequenceReader* reader, std::size_t depth) : reader_(reader), depth_(depth) {
    thread_ = std::thread([this] { run(); });
  }
  ~Prefetcher() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  // Next frame in order; false at the end.
  bool next(Item* item) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return !queue_.empty() || done_; });
    if (queue_.empty()) return false;
    *item = std::move(queue_.front());
    queue_.pop_front();
    cv_.notify_all();
    return true;
  }

 private:
  void run() {
    while (true) {
      Item item;
      const bool more = reader_->next(&item.t_s, &item.gray, &item.warning);
      std::unique_lock<std::mutex> lock(mutex_);
      if (!more) {
        done_ = true;
        cv_.notify_all();
        return;
      }
      cv_.wait(lock, [this] { return queue_.size() < depth_ || stop_; });
      if (stop_) return;
      queue_.push_back(std::move(item));
      cv_.notify_all();
    }
  }

  SequenceReader* reader_;
  std::size_t depth_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  bool done_ = false, stop_ = false;
  std::thread thread_;
};

}  // namespace

int main(int argc, char** argv) {
  Args args;
  int rc = 0;
  if (!parseArgs(argc, argv, &args, &rc)) return rc;

  PipelineConfig cfg;
  std::string error;
  if (!loadPipelineConfigFile(args.config, &cfg, &error)) {
    std::fprintf(stderr, "offline: invalid configuration %s:\n%s\n", args.config.c_str(), error.c_str());
    return 1;
  }
  std::printf("config: %s\n", args.config.c_str());
  struct stat st;
  if (args.asl_calibration && ::stat(args.input.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    std::string applied;
    if (!applyAslCalibration(args.input, &cfg, &applied, &error)) {
      std::fprintf(stderr, "offline: the ASL folder's calibration is invalid:\n%s\n", error.c_str());
      return 1;
    }
    if (!applied.empty()) std::printf("ASL folder calibration used over the config's:\n%s", applied.c_str());
  }
  {
    std::ostringstream os;
    cfg.print(os);
    if (!args.quiet) std::printf("%s", os.str().c_str());
  }

  std::unique_ptr<SequenceReader> reader = openSequence(args.input, args.image_topic, args.imu_topic, &error);
  if (!reader) {
    std::fprintf(stderr, "offline: %s\n", error.c_str());
    return 1;
  }
  if (!makeDirs(args.out)) {
    std::fprintf(stderr, "offline: cannot create %s\n", args.out.c_str());
    return 1;
  }
  TrajectoryWriter traj;
  TimingWriter timing;
  if (!traj.open(args.out, &error) || !timing.open(args.out + "/timing.csv", &error)) {
    std::fprintf(stderr, "offline: %s\n", error.c_str());
    return 1;
  }
  std::unique_ptr<Frontend> frontend = makeFrontend(cfg);
  std::unique_ptr<Estimator> estimator = makeEstimator(cfg);

  const std::vector<ImuSample>& imu = reader->imu();
  std::printf("input: %s: %zu images, %zu IMU samples\n", reader->describe().c_str(), reader->numImages(), imu.size());

  std::size_t next_imu = 0, imu_fed = 0, imu_dropped = 0, frames = 0, frames_bad = 0, resets = 0;
  double last_imu_t = -1e300, first_t = 0.0, last_t = 0.0, init_t = -1.0;
  double imu_backend_ms = 0.0;
  std::vector<double> fe_ms, be_ms;
  std::size_t warnings_printed = 0;
  auto warn = [&](const std::string& w) {
    // Every warning counts; the first ones are printed, then one in 100 (a long run stays readable).
    if (warnings_printed < 20 || warnings_printed % 100 == 0) std::fprintf(stderr, "\nwarning: %s\n", w.c_str());
    ++warnings_printed;
  };
  auto feedImu = [&](const ImuSample& s) {
    if (!s.allFinite() || s.t_s <= last_imu_t) {
      ++imu_dropped;
      return;
    }
    last_imu_t = s.t_s;
    frontend->addImu(s);
    std::string w;
    const auto t0 = Clock::now();
    const bool ok = estimator->addImu(s, &w);
    imu_backend_ms += msSince(t0);
    if (!ok) ++imu_dropped;
    if (!w.empty()) warn("IMU " + w);
    ++imu_fed;
  };
  auto handleOutput = [&](const EstimatorOutput& out, FrameTiming* ft) {
    if (out.just_initialized) {
      init_t = out.state.t_s;
      std::printf("initialized at t = %.3f s (%.2f s after the first image)\n", init_t, init_t - first_t);
    }
    if (out.health == Health::kDiverged) {
      ++resets;
      warn("filter diverged at " + std::to_string(out.state.t_s) + " (" + out.health_message + "): reset");
      estimator->reset();
      return;
    }
    if (out.initialized) traj.write(out.state, out.P_imu);
    if (ft) {
      ft->be = out.timings;
      ft->features_used = out.features_used;
      ft->initialized = out.initialized;
      ft->zupt = out.zupt_applied;
    }
  };

  Progress progress(reader->numImages(), !args.quiet && ::isatty(2));
  const auto run_start = Clock::now();
  Prefetcher prefetch(reader.get(), 8);
  Prefetcher::Item item;
  std::string warning;
  while (prefetch.next(&item)) {
    if (args.max_frames >= 0 && static_cast<long>(frames) >= args.max_frames) break;
    const double t_cam = item.t_s;
    const cv::Mat& gray = item.gray;
    if (gray.empty()) {
      ++frames_bad;
      warn(item.warning);
      continue;
    }
    const double t = t_cam + cfg.timeshift_cam_imu_s;
    if (frames == 0) first_t = t;
    // IMU up to t, then the first sample after t: the IMU covers the image time.
    while (next_imu < imu.size() && imu[next_imu].t_s <= t) feedImu(imu[next_imu++]);
    if (next_imu < imu.size() && last_imu_t < t) feedImu(imu[next_imu++]);

    FrameTiming ft;
    ft.t_s = t;
    FeatureFrame frame;
    auto t0 = Clock::now();
    const bool have_frame = frontend->process(gray, t, &frame, &warning);
    ft.frontend_ms = msSince(t0);
    if (!warning.empty()) warn("front-end at " + std::to_string(t) + ": " + warning);
    ft.backend_ms = imu_backend_ms;
    imu_backend_ms = 0.0;
    if (have_frame) {
      ft.fe = frame.timings;
      ft.features = static_cast<int>(frame.features.size());
      ft.max_displacement_px = frame.max_displacement_px;
      EstimatorOutput out;
      t0 = Clock::now();
      const bool ok = estimator->addFeatures(frame, &out, &warning);
      ft.backend_ms += msSince(t0);
      if (!warning.empty()) warn("filter at " + std::to_string(t) + ": " + warning);
      if (ok && out.frame_processed) {
        handleOutput(out, &ft);
      } else if (!ok && out.health == Health::kDiverged) {
        ++resets;  // the facade refuses frames once diverged: reset, as the nodelet does
        warn("filter diverged at " + std::to_string(t) + " (" + out.health_message + "): reset");
        estimator->reset();
      }
      while (estimator->popOutput(&out)) handleOutput(out, nullptr);
    } else {
      ++frames_bad;
    }
    timing.write(ft);
    fe_ms.push_back(ft.frontend_ms);
    be_ms.push_back(ft.backend_ms);
    ++frames;
    last_t = t;
    progress.update(frames, last_t - first_t, msSince(run_start) * 1e-3);
  }
  const double wall_s = msSince(run_start) * 1e-3;
  const double data_s = last_t - first_t;
  const double rtf = wall_s > 0.0 ? data_s / wall_s : 0.0;

  std::printf("frames: %zu processed, %zu refused or unreadable; IMU: %zu fed, %zu dropped; filter resets: %zu\n",
              frames, frames_bad, imu_fed, imu_dropped, resets);
  std::printf("trajectory: %zu poses -> %s/trajectory.tum, trajectory.csv; timing -> %s/timing.csv\n", traj.lines(),
              args.out.c_str(), args.out.c_str());
  if (init_t < 0.0) std::printf("warning: the filter never initialized (no still scene found)\n");
  std::printf("frontend ms/frame: median %.2f p95 %.2f | backend ms/frame: median %.2f p95 %.2f\n",
              percentile(fe_ms, 0.5), percentile(fe_ms, 0.95), percentile(be_ms, 0.5), percentile(be_ms, 0.95));
  std::printf("data %.2f s in %.2f s wall\n", data_s, wall_s);
  std::printf("REALTIME_FACTOR=%.2f\n", rtf);
  return traj.lines() > 0 ? 0 : 3;
}
