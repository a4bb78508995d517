// Offline runner: a bag or an EuRoC ASL folder in, trajectory + per-frame timing out, as fast as the
// CPU allows, no roscore. Runs the same Frontend and Estimator as the nodelets, fed in time order:
// before an image at t, every IMU sample up to t and the first one after it (so the IMU covers t,
// exactly the condition the nodelets wait for).
//
// Usage: offline --input BAG_OR_ASL_DIR --out DIR [--config YAML] [--set KEY=VALUE]... [--image-topic T]
//                [--imu-topic T] [--no-asl-calibration] [--max-frames N] [--start-s S] [--serial] [--quiet]
//                [--features-out CSV] [--opencv-threads N]
//        offline --print-parameters markdown|yaml   (every option with its default: docs/parameters.md)
// The front-end of a frame runs beside the back-end of the previous ones (two threads, as the
// nodelets); --serial runs them one after the other (the same results, for timing comparisons).
// --opencv-threads N (default 1; 0: OpenCV's own default, one per core): the runner's own threads
// (decoding, front-end, back-end) already fill a 2-core machine, and OpenCV's pool workers then
// only compete with them: six alternating pairs on V1_02's 60 s render gave 1.01-1.20x the
// real-time factor of the pool and 9 % less CPU time (docs/ros.md, "Offline speed"). The results
// do not depend on it.
// --start-s S skips the first S seconds of the input (images and IMU), as if the recording had
// started there: a flying start when the sequence is in motion by then.
// --features-out CSV writes every feature observation the front-end output (image stamp, track id,
// raw pixel, track length): scripts/track_accuracy measures them against a render's geometry.
// The summary goes to stdout; its last line is REALTIME_FACTOR=<value>. Exit code: 0 ok, 1 invalid
// configuration or input (an input that cannot be read to its end: the trajectory up to
// there is still written), 2 usage, 3 no pose at all.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "mono_msckf/core/config/pipeline_config.h"
#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/filter/update.h"
#include "mono_msckf/core/frontend/gyro_bias_feedback.h"
#include "mono_msckf/ros/adapter_options.h"
#include "mono_msckf/ros/imu_intake.h"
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
  std::vector<std::string> overrides;  // --set section/key=value
  std::string print_parameters;        // markdown | yaml: print the reference and exit
  std::string image_topic = "/cam0/image_raw", imu_topic = "/imu0";
  bool asl_calibration = true, quiet = false;
  long max_frames = -1;
  double start_s = 0.0;
  bool serial = false;
  int opencv_threads = 1;    // cv::setNumThreads; 0: OpenCV's default
  std::string features_out;  // CSV of every front-end observation; empty: none
};

int usage(const char* msg) {
  if (msg) std::fprintf(stderr, "offline: %s\n", msg);
  std::fprintf(stderr,
               "usage: offline --input BAG_OR_ASL_DIR --out DIR [--config YAML] [--set KEY=VALUE]...\n"
               "               [--image-topic T] [--imu-topic T] [--no-asl-calibration] [--max-frames N]\n"
               "               [--start-s S] [--serial] [--quiet] [--features-out CSV] [--opencv-threads N]\n"
               "       offline --print-parameters markdown|yaml\n"
               "  --set estimator/max_clones=30 overrides one key of the config (repeatable);\n"
               "  --print-parameters prints every option with its default, unit and check.\n"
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
    if (k == "--set" && value(&v)) {
      a->overrides.push_back(v);
      continue;
    }
    if (k == "--print-parameters" && value(&a->print_parameters)) {
      if (a->print_parameters != "markdown" && a->print_parameters != "yaml") {
        *rc = usage("--print-parameters takes markdown or yaml");
        return false;
      }
      return true;
    }
    if (k == "--image-topic" && value(&a->image_topic)) continue;
    if (k == "--imu-topic" && value(&a->imu_topic)) continue;
    if (k == "--max-frames" && value(&v)) {
      a->max_frames = std::atol(v.c_str());
      continue;
    }
    if (k == "--start-s" && value(&v)) {
      char* end = nullptr;
      a->start_s = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(a->start_s >= 0.0)) {
        *rc = usage(("--start-s needs a number of seconds >= 0, not '" + v + "'").c_str());
        return false;
      }
      continue;
    }
    if (k == "--serial") {
      a->serial = true;
      continue;
    }
    if (k == "--features-out" && value(&a->features_out)) continue;
    if (k == "--opencv-threads" && value(&v)) {
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || n < 0 || n > 64) {
        *rc = usage(("--opencv-threads needs a count in [0, 64], not '" + v + "'").c_str());
        return false;
      }
      a->opencv_threads = static_cast<int>(n);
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
// as much as the front-end, and the runner should measure the pipeline, not the PNG library. The
// same thread does the front-end's per-image work (Frontend::prepare: pyramid, ORB integral image),
// which needs no track state: it leaves the front-end thread, the pipeline's slower half.
class Prefetcher {
 public:
  struct Item {
    double t_s = 0.0;
    cv::Mat gray;
    std::string warning;
    bool prepared_valid = false;  // `prepared` holds Frontend::prepare(gray)
    PreparedImage prepared;
  };
  // frontend: prepares each decoded image when not null (only its const prepare() is called here).
  Prefetcher(SequenceReader* reader, std::size_t depth, const Frontend* frontend)
      : reader_(reader), depth_(depth), frontend_(frontend) {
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
  // An exception the reader let through (empty when none).
  std::string error() {
    std::lock_guard<std::mutex> lock(mutex_);
    return error_;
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
      bool more = false;
      try {
        more = reader_->next(&item.t_s, &item.gray, &item.warning);
        if (more && frontend_ && !item.gray.empty()) {
          frontend_->prepare(item.gray, &item.prepared);
          item.prepared_valid = true;
        }
      } catch (const std::exception& e) {
        // Readers report their own errors; anything else must still end the run cleanly, not in
        // std::terminate on this thread.
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::string("reading the input failed: ") + e.what();
      }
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
  const Frontend* frontend_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  bool done_ = false, stop_ = false;
  std::string error_;
  std::thread thread_;
};

// Every IMU sample through the nodelets' intake and stream checks (lone wild stamps dropped, the stream kept),
// then in stamp order: the runner merges IMU and images by stamp, as the nodelets see them.
std::vector<ImuSample> cleanImu(const std::vector<ImuSample>& raw, ImuIntake* intake,
                                const std::function<void(const std::string&)>& warn) {
  std::vector<ImuSample> clean;
  clean.reserve(raw.size());
  const auto keep = [&](const ImuStreamCheck::Result& r) {
    if (!r.message.empty()) warn(r.message);
    if (r.action != ImuStreamCheck::Action::kDrop) clean.push_back(r.sample);
  };
  for (const ImuSample& s : raw) intake->push(s);  // the intake holds them all (its capacity: raw.size() + 1)
  intake->drain(keep);
  std::stable_sort(clean.begin(), clean.end(), [](const ImuSample& a, const ImuSample& b) { return a.t_s < b.t_s; });
  std::vector<ImuSample> ordered;
  ordered.reserve(clean.size());
  for (const ImuSample& s : clean) {
    if (!ordered.empty() && !(s.t_s > ordered.back().t_s)) {
      intake->countDropped();
      continue;
    }
    ordered.push_back(s);
  }
  return ordered;
}

class OfflineRun {
 public:
  // One image's way through the runner: the front-end half fills it, the back-end half takes it on.
  struct FrameJob {
    bool bad = false;          // refused before the front-end (unreadable, not a positive time)
    std::string bad_warning;
    bool have_frame = false;
    FeatureFrame frame;
    FrameTiming ft;
  };

  OfflineRun(const Args& args, const PipelineConfig& cfg) : args_(args), cfg_(cfg) {}

  // Opens the input and the outputs; false (message printed) if one cannot be.
  bool open() {
    std::string error;
    reader_ = openSequence(args_.input, args_.image_topic, args_.imu_topic, &error);
    if (!reader_) return fail(error);
    if (!makeDirs(args_.out)) return fail("cannot create " + args_.out);
    if (!traj_.open(args_.out, &error) || !timing_.open(args_.out + "/timing.csv", &error) ||
        !inits_.open(args_.out, &error))
      return fail(error);
    if (!args_.features_out.empty()) {
      features_out_.reset(std::fopen(args_.features_out.c_str(), "w"));
      if (!features_out_) return fail("cannot write --features-out " + args_.features_out + ": " + std::strerror(errno));
      std::fprintf(features_out_.get(), "# image_t_s,track_id,u_px,v_px,track_length\n");
    }
    frontend_ = makeFrontend(cfg_);
    estimator_ = makeEstimator(cfg_);
    intake_.configure(reader_->imu().size() + 1, TimeGuardOptions(), cfg_.imu_rate_hz);
    imu_ = cleanImu(reader_->imu(), &intake_, [this](const std::string& w) { warn(w); });
    std::printf("input: %s: %zu images, %zu IMU samples (%zu usable); OpenCV threads: %d\n",
                reader_->describe().c_str(), reader_->numImages(), reader_->imu().size(), imu_.size(),
                cv::getNumThreads());
    return true;
  }

  void run() {
    Progress progress(reader_->numImages(), !args_.quiet && ::isatty(2));
    run_start_ = Clock::now();
    Prefetcher prefetch(reader_.get(), 8, frontend_.get());
    if (args_.serial || gyro_bias_.lagFrames() < 1) runSerial(&prefetch, &progress);
    else runPipelined(&prefetch, &progress);
    wall_s_ = msSince(run_start_) * 1e-3;
    read_error_ = reader_->error();
    if (read_error_.empty()) read_error_ = prefetch.error();
  }

  // The front-end half over the input, each image's job handed on in order.
  void frontLoop(Prefetcher* prefetch, const std::function<void(FrameJob&&)>& hand_on) {
    Prefetcher::Item item;
    long good = 0;
    while (prefetch->next(&item)) {
      if (args_.max_frames >= 0 && good >= args_.max_frames) break;
      if (beforeStart(item)) continue;
      FrameJob job;
      if (frontStage(item, &job)) ++good;
      hand_on(std::move(job));
    }
  }

  void runSerial(Prefetcher* prefetch, Progress* progress) {
    frontLoop(prefetch, [&](FrameJob&& job) {
      backStage(&job);
      progress->update(frames_, last_t_ - first_t_, msSince(run_start_) * 1e-3);
    });
  }

  // The front-end of frame k runs on this thread while the back-end works on frame k-1 on
  // another, as the two nodelets do: on two cores the pipeline's rate is that of its slower half.
  void runPipelined(Prefetcher* prefetch, Progress* progress) {
    std::mutex m;
    std::condition_variable cv;
    std::deque<FrameJob> queue;
    bool done = false;
    const std::size_t depth = static_cast<std::size_t>(std::max(1, gyro_bias_.lagFrames()));
    std::thread back([&] {
      while (true) {
        FrameJob job;
        {
          std::unique_lock<std::mutex> lock(m);
          cv.wait(lock, [&] { return !queue.empty() || done; });
          if (queue.empty()) return;
          job = std::move(queue.front());
          queue.pop_front();
        }
        cv.notify_all();
        backStage(&job);
        progress->update(frames_, last_t_ - first_t_, msSince(run_start_) * 1e-3);
      }
    });
    frontLoop(prefetch, [&](FrameJob&& job) {
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return queue.size() < depth; });
      queue.push_back(std::move(job));
      cv.notify_all();
    });
    {
      std::lock_guard<std::mutex> lock(m);
      done = true;
    }
    cv.notify_all();
    back.join();
  }

  // Prints the summary; the exit code: 0 ok, 1 the input could not be read to its end, 3 no pose.
  int summary() const {
    const double data_s = last_t_ - first_t_;
    const double rtf = wall_s_ > 0.0 ? data_s / wall_s_ : 0.0;
    std::printf("frames: %zu processed, %zu refused or unreadable; IMU: %zu fed, %zu dropped (%zu lone wild stamps); "
                "filter resets: %zu\n",
                frames_, frames_bad_, imu_fed_, intake_.check().dropped() + imu_refused_, intake_.check().wild(), resets_);
    std::printf("trajectory: %zu poses -> %s/trajectory.tum, trajectory.csv; timing -> %s/timing.csv\n", traj_.lines(),
                args_.out.c_str(), args_.out.c_str());
    std::printf("health: %zu frames degraded (health monitor)\n", frames_degraded_);
    writeCalibration();
    if (cfg_.estimator.estimate_time_offset)
      std::printf("time offset: timeshift_cam_imu %.3f ms = configured %.3f ms + estimate %.3f ms (std %.3f ms, "
                  "%d implausible resets)\n",
                  1e3 * (cfg_.timeshift_cam_imu_s + last_initialized_.time_offset_s), 1e3 * cfg_.timeshift_cam_imu_s,
                  1e3 * last_initialized_.time_offset_s, 1e3 * last_initialized_.time_offset_std_s,
                  last_initialized_.time_offset_resets);
    if (cfg_.estimator.intrinsicsEstimated()) {
      const Eigen::Matrix<double, 8, 1>& k = last_initialized_.camera_parameters;
      const Eigen::Matrix<double, 8, 1>& sd = last_initialized_.camera_parameters_std;
      std::printf("intrinsics: fx %.3f fy %.3f cx %.3f cy %.3f px (std %.3f %.3f %.3f %.3f), distortion [%.5f %.5f %.6f %.6f] "
                  "(std %.5f %.5f %.6f %.6f), %d implausible resets\n",
                  k[0], k[1], k[2], k[3], sd[0], sd[1], sd[2], sd[3], k[4], k[5], k[6], k[7], sd[4], sd[5], sd[6], sd[7],
                  last_initialized_.intrinsics_resets);
    }
    if (init_t_ >= 0.0)
      std::printf("image noise: %.3f px per coordinate in use at the end (configured %.3f px, %s)\n",
                  last_initialized_.pixel_noise_px, cfg_.estimator.pixel_noise_std_px,
                  cfg_.estimator.pixel_noise.adaptive ? "measured at start-up, never below the config" : "fixed");
    if (init_t_ >= 0.0) {
      const ImuNoise& c = cfg_.estimator.propagator.noise;
      const ImuNoise& u = last_initialized_.imu_noise;
      std::printf("IMU noise in use at the end: gyro %.3g rad/s/sqrt(Hz) (%.1fx configured), accel %.3g m/s^2/sqrt(Hz) "
                  "(%.1fx) (%s)\n",
                  u.gyro_noise_density, u.gyro_noise_density / c.gyro_noise_density, u.accel_noise_density,
                  u.accel_noise_density / c.accel_noise_density,
                  cfg_.estimator.imu_noise.adaptive ? "measured from the samples, never below the config" : "fixed");
    }
    if (init_t_ < 0.0) std::printf("warning: the filter never initialized (no still scene, no motion it could start from)\n");
    std::printf("frontend ms/frame: median %.2f p95 %.2f | backend ms/frame: median %.2f p95 %.2f (EKF kernels %s)\n",
                percentile(fe_ms_, 0.5), percentile(fe_ms_, 0.95), percentile(be_ms_, 0.5), percentile(be_ms_, 0.95),
                correctionKernelsInUse());
    std::printf("data %.2f s in %.2f s wall\n", data_s, wall_s_);
    if (!read_error_.empty())
      std::fprintf(stderr, "offline: error: %s; the trajectory up to there is written\n", read_error_.c_str());
    std::printf("REALTIME_FACTOR=%.2f\n", rtf);
    if (!read_error_.empty()) return 1;
    return traj_.lines() > 0 ? 0 : 3;
  }

 private:
  static bool fail(const std::string& msg) {
    std::fprintf(stderr, "offline: %s\n", msg.c_str());
    return false;
  }

  // The calibration the run ended with, in the formats it can be read back from (camchain, sensor.yaml).
  void writeCalibration() const {
    if (!last_initialized_.initialized) return;
    std::string summary, error;
    if (writeEstimatedCalibration(args_.out, cfg_, last_initialized_,
                                  "offline runner on " + args_.input + ", " + std::to_string(frames_) + " frames",
                                  &summary, &error))
      std::printf("calibration: %s\n", summary.c_str());
    else
      std::fprintf(stderr, "offline: %s\n", error.c_str());
  }

  // Every warning counts; the first ones are printed, then one in 100 (a long run stays readable).
  // always: a line that must never be thinned out (a divergence).
  void warn(const std::string& w, bool always = false) {
    std::lock_guard<std::mutex> lock(warn_mutex_);
    if (always || warnings_printed_ < 20 || warnings_printed_ % 100 == 0)
      std::fprintf(stderr, "\nwarning: %s\n", w.c_str());
    ++warnings_printed_;
  }

  // One line per observation; the stamp is the image's own (before timeshift_cam_imu).
  void writeFeatures(double image_t_s, const FeatureFrame& frame) {
    for (const auto& f : frame.features)
      std::fprintf(features_out_.get(), "%.9f,%llu,%.4f,%.4f,%d\n", image_t_s, static_cast<unsigned long long>(f.id),
                   f.px.x(), f.px.y(), f.track_length);
  }

  void feedFrontendImuUpTo(double t) {
    // The front-end integrates the gyro between its frame times only: IMU up to t and one after.
    while (next_imu_fe_ < imu_.size() && imu_[next_imu_fe_].t_s <= t) frontend_->addImu(imu_[next_imu_fe_++]);
    if (next_imu_fe_ < imu_.size() && (next_imu_fe_ == 0 || imu_[next_imu_fe_ - 1].t_s < t))
      frontend_->addImu(imu_[next_imu_fe_++]);
  }

  void feedEstimatorImu(const ImuSample& s) {
    std::string w;
    const auto t0 = Clock::now();
    if (!estimator_->addImu(s, &w)) ++imu_refused_;
    imu_backend_ms_ += msSince(t0);
    if (!w.empty()) warn("IMU " + w);
    ++imu_fed_;
  }

  // IMU up to t, then the first sample after t: the IMU covers the image time.
  void feedEstimatorImuUpTo(double t) {
    while (next_imu_ < imu_.size() && imu_[next_imu_].t_s <= t) feedEstimatorImu(imu_[next_imu_++]);
    if (next_imu_ < imu_.size() && (next_imu_ == 0 || imu_[next_imu_ - 1].t_s < t))
      feedEstimatorImu(imu_[next_imu_++]);
  }

  // --start-s: true for an image before the start; at the first image after it, the IMU before it
  // is skipped too (never fed: the run begins as a recording started there would).
  bool beforeStart(const Prefetcher::Item& item) {
    if (!(args_.start_s > 0.0) || started_) return false;
    if (start_stamp_ < -1e299) start_stamp_ = item.t_s + args_.start_s;
    if (item.t_s < start_stamp_) {
      ++skipped_images_;
      return true;
    }
    const std::size_t imu_before = next_imu_;
    while (next_imu_ < imu_.size() && imu_[next_imu_].t_s < item.t_s + cfg_.timeshift_cam_imu_s) ++next_imu_;
    next_imu_fe_ = next_imu_;
    std::printf("start: %.3f s into the input (t = %.3f s): %zu images and %zu IMU samples before it skipped\n",
                args_.start_s, item.t_s, skipped_images_, next_imu_ - imu_before);
    started_ = true;
    return false;
  }

  // Front-end half (the front-end thread when pipelined). False for an image refused before it.
  bool frontStage(Prefetcher::Item& item, FrameJob* job) {
    if (item.gray.empty()) {
      job->bad = true;
      job->bad_warning = item.warning;
      return false;
    }
    const double t = item.t_s + cfg_.timeshift_cam_imu_s;
    if (!(t > 0.0)) {
      job->bad = true;
      job->bad_warning = "image stamp " + std::to_string(item.t_s) + " + timeshift_cam_imu is not a positive time: dropped";
      return false;
    }
    job->ft.t_s = t;
    feedFrontendImuUpTo(t);
    frontend_->setGyroBias(biasForFrame(t));
    std::string warning;
    const auto t0 = Clock::now();
    // The preparation's cost counts as the front-end's, wherever it ran.
    const double prepare_ms = item.prepared_valid ? item.prepared.total_ms : 0.0;
    job->have_frame = item.prepared_valid ? frontend_->process(std::move(item.prepared), t, &job->frame, &warning)
                                          : frontend_->process(item.gray, t, &job->frame, &warning);
    job->ft.frontend_ms = msSince(t0) + prepare_ms;
    if (!warning.empty()) warn("front-end at " + std::to_string(t) + ": " + warning);
    if (job->have_frame && features_out_) writeFeatures(item.t_s, job->frame);
    if (job->have_frame) {
      job->ft.fe = job->frame.timings;
      job->ft.features = static_cast<int>(job->frame.features.size());
      job->ft.max_displacement_px = job->frame.max_displacement_px;
    }
    return true;
  }

  // Back-end half (the back-end thread when pipelined), in frame order.
  void backStage(FrameJob* job) {
    if (job->bad) {
      ++frames_bad_;
      warn(job->bad_warning);
      return;
    }
    FrameTiming& ft = job->ft;
    const double t = ft.t_s;
    if (frames_ == 0) first_t_ = t;
    // A frame taken after its stamp (t_d > 0) needs the IMU up to stamp + t_d.
    feedEstimatorImuUpTo(t + std::max(0.0, last_initialized_.time_offset_s));
    ft.backend_ms = imu_backend_ms_;
    imu_backend_ms_ = 0.0;
    if (job->have_frame) {
      EstimatorOutput out;
      std::string warning;
      const auto t0 = Clock::now();
      const bool ok = estimator_->addFeatures(job->frame, &out, &warning);
      ft.backend_ms += msSince(t0);
      if (!warning.empty()) warn("filter at " + std::to_string(t) + ": " + warning);
      // A refused frame of a diverged filter comes back with !ok: handled like any diverged output.
      if ((ok && out.frame_processed) || out.health == Health::kDiverged) handleOutput(out, &ft);
      while (estimator_->popOutput(&out)) handleOutput(out, nullptr);
    } else {
      ++frames_bad_;
    }
    timing_.write(ft);
    fe_ms_.push_back(ft.frontend_ms);
    be_ms_.push_back(ft.backend_ms);
    ++frames_;
    last_t_ = t;
    frameDone();
  }

  // The bias the front-end uses for the frame at t: the back-end's estimate of the frame
  // lag_frames before it (core/frontend/gyro_bias_feedback.h). Pipelined, the front-end may be
  // ahead of the back-end by fewer frames than that, so it waits until that frame is through: the
  // bias, and so the run, is the serial run's.
  Vec3 biasForFrame(double t) {
    std::unique_lock<std::mutex> lock(bias_mutex_);
    const long need = front_frames_ - gyro_bias_.lagFrames() + 1;
    bias_cv_.wait(lock, [&] { return back_frames_ >= need; });
    ++front_frames_;
    return gyro_bias_.biasForFrame(t);
  }
  void frameDone() {
    {
      std::lock_guard<std::mutex> lock(bias_mutex_);
      ++back_frames_;
    }
    bias_cv_.notify_all();
  }

  void handleOutput(const EstimatorOutput& out, FrameTiming* ft) {
    if (out.just_initialized) {
      init_t_ = out.state.t_s;
      std::printf("initialized at t = %.3f s (%.2f s after the first image) from %s\n", init_t_, init_t_ - first_t_,
                  toString(out.init_method));
      inits_.write(out);
    }
    if (out.health == Health::kDiverged) {
      // The one place the runner reacts to a divergence, as the nodelet does: reset, re-initialize.
      ++resets_;
      warn("filter diverged at " + std::to_string(out.frame_t_s) + " (" + out.health_message + "): reset", true);
      estimator_->reset();
      return;
    }
    if (out.health == Health::kDegraded) ++frames_degraded_;
    if (out.initialized) {
      last_initialized_ = out;
      // The front-end's rotation prediction (KLT seeds, gyro-steered ORB) uses the estimated bias,
      // with the nodelets' lag (core/frontend/gyro_bias_feedback.h).
      std::lock_guard<std::mutex> lock(bias_mutex_);
      gyro_bias_.addEstimate(out.frame_t_s, out.state.bg_rad_s);
    }
    if (out.initialized) traj_.write(out.state, out.P_imu);
    if (ft) {
      ft->be = out.timings;
      ft->features_used = out.features_used;
      ft->initialized = out.initialized;
      ft->zupt = out.zupt_applied;
      ft->slam_features = out.slam_features;
      ft->slam_updates = out.slam_updates;
    }
  }

  const Args& args_;
  const PipelineConfig& cfg_;
  std::unique_ptr<SequenceReader> reader_;
  std::unique_ptr<Frontend> frontend_;
  std::unique_ptr<Estimator> estimator_;
  TrajectoryWriter traj_;
  TimingWriter timing_;
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::unique_ptr<std::FILE, FileCloser> features_out_;  // --features-out
  InitializationWriter inits_;
  double start_stamp_ = -1e300;
  bool started_ = false;
  std::size_t skipped_images_ = 0;
  ImuIntake intake_;
  std::vector<ImuSample> imu_;
  std::size_t next_imu_fe_ = 0;  // the front-end's IMU cursor (next_imu_: the estimator's)
  std::size_t next_imu_ = 0, imu_fed_ = 0, imu_refused_ = 0, frames_ = 0, frames_bad_ = 0, resets_ = 0;
  std::size_t frames_degraded_ = 0;  // frames the health monitor marked kDegraded (symptom, no reset)
  std::size_t warnings_printed_ = 0;
  double first_t_ = 0.0, last_t_ = 0.0, init_t_ = -1.0, imu_backend_ms_ = 0.0, wall_s_ = 0.0;
  GyroBiasFeedback gyro_bias_;
  std::mutex bias_mutex_, warn_mutex_;
  std::condition_variable bias_cv_;
  long front_frames_ = 0, back_frames_ = 0;  // frames through biasForFrame / through the back-end
  EstimatorOutput last_initialized_;  // the last initialized output: t_d, calibration write-back
  std::vector<double> fe_ms_, be_ms_;
  Clock::time_point run_start_;
  std::string read_error_;
};

// The configuration file, then an ASL folder's own calibration over it; false (printed) if invalid.
bool loadConfig(const Args& args, PipelineConfig* cfg) {
  std::string error;
  if (!loadPipelineConfigFile(args.config, cfg, &error, args.overrides)) {
    std::fprintf(stderr, "offline: invalid configuration %s:\n%s\n", args.config.c_str(), error.c_str());
    return false;
  }
  std::printf("config: %s\n", args.config.c_str());
  struct stat st;
  if (args.asl_calibration && ::stat(args.input.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    std::string applied;
    if (!applyAslCalibration(args.input, cfg, &applied, &error)) {
      std::fprintf(stderr, "offline: the ASL folder's calibration is invalid:\n%s\n", error.c_str());
      return false;
    }
    if (!applied.empty()) std::printf("ASL folder calibration used over the config's:\n%s", applied.c_str());
  }
  if (!args.quiet) {
    std::ostringstream os;
    cfg->print(os);
    std::printf("%s", os.str().c_str());
  }
  return true;
}

// Every frontend/, estimator/ and ros/ key with its default; the markdown form is docs/parameters.md.
void printParameterReference(std::ostream& os, bool markdown) {
  const char* intro =
      "Every key below is optional: a key left out keeps the default shown. A key that is not listed is an\n"
      "error at start-up, as is a value outside its valid range (each one named). The camera/ and imu/\n"
      "calibration blocks are required: see config/euroc.yaml. Generated by `scripts/offline\n"
      "--print-parameters markdown` from the option lists beside each options struct (config/option_list.h).\n";
  if (markdown) {
    os << "# Parameters\n\n" << intro;
    os << "\n## frontend/ (image processor nodelet, offline runner)\n\n";
    writeMarkdown(os, "frontend", frontendOptionList(), FrontendOptions());
    os << "\n## estimator/ (MSCKF nodelet, offline runner)\n\n";
    writeMarkdown(os, "estimator", estimatorOptionList(), EstimatorOptions());
    os << "\n## ros/ (nodelets only)\n\n";
    writeMarkdown(os, "ros", adapterOptionList(), AdapterOptions());
    return;
  }
  std::istringstream lines(intro);
  for (std::string line; std::getline(lines, line);) os << "# " << line << "\n";
  writeYaml(os, "frontend", frontendOptionList(), FrontendOptions());
  writeYaml(os, "estimator", estimatorOptionList(), EstimatorOptions());
  writeYaml(os, "ros", adapterOptionList(), AdapterOptions());
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  int rc = 0;
  if (!parseArgs(argc, argv, &args, &rc)) return rc;
  if (!args.print_parameters.empty()) {
    printParameterReference(std::cout, args.print_parameters == "markdown");
    return 0;
  }
  PipelineConfig cfg;
  if (!loadConfig(args, &cfg)) return 1;
  // 0 restores OpenCV's default (one thread per core), which cv::setNumThreads takes as a negative count.
  cv::setNumThreads(args.opencv_threads > 0 ? args.opencv_threads : -1);
  OfflineRun run(args, cfg);
  if (!run.open()) return 1;
  run.run();
  return run.summary();
}
