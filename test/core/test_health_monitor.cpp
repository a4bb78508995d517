// Divergence monitor (filter/health_monitor.h): the checks and their hysteresis on synthetic
// statistics, then end to end on the feature-level simulator: faults injected mid-run (a camera
// turned on its mount, an IMU scale error) must be reported kDegraded and then kDiverged, within
// 3 s of data for a camera tilted 8 deg and an accelerometer scaled by 1.05, and clean runs of
// every simulated motion must never be flagged.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <future>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/health_monitor.h"
#include "support/feature_sim.h"
#include "support/sim_runner.h"

using namespace mono_msckf;
using namespace mono_msckf::test;

namespace {

// One healthy-looking frame at 20 Hz: 8 gate-tested features of 10 rows each.
FrameHealthInput frameAt(double t, double nis_per_dof = 1.0, int rejected = 0, double pos_std = 0.05) {
  FrameHealthInput in;
  in.t_s = t;
  in.gate_tested = 8;
  in.gate_rejected = rejected;
  in.gate_dof = 80;
  in.gate_nis = nis_per_dof * in.gate_dof;
  in.pos_std_m = pos_std;
  return in;
}

constexpr double kFrameDt = 0.05;

}  // namespace

TEST(HealthMonitor, NisCheckWarnsThenDivergesAndRecoversWithHysteresis) {
  HealthMonitorOptions o;  // defaults: window 1 s, 30 features, NIS 1.5, release at 1.25, diverged after 1.5 s
  HealthMonitor m(o);
  std::string msg;
  HealthStatistics st;
  double t = 0.0;
  for (int i = 0; i < 40; ++i, t += kFrameDt) ASSERT_EQ(m.addFrame(frameAt(t), &msg, &st), Health::kOk) << msg;
  EXPECT_NEAR(st.nis_per_dof, 1.0, 1e-12);
  EXPECT_EQ(st.gate_features, 160);  // 20 frames of 8 in the 1 s window
  // NIS 2 per dof from now on: the window average crosses 1.5 once more than half of it is bad.
  const double t_fault = t;
  Health h = Health::kOk;
  for (; h == Health::kOk; t += kFrameDt) h = m.addFrame(frameAt(t, 2.0), &msg, &st);
  const double t_warn = t - kFrameDt;
  EXPECT_EQ(h, Health::kDegraded);
  EXPECT_GT(st.nis_per_dof, 1.5);
  EXPECT_NEAR(t_warn - t_fault, 0.50, 1e-9);  // the 11th frame at 2.0 of 20 in the window: 1.55
  EXPECT_NE(msg.find("health_max_nis_per_dof"), std::string::npos) << msg;
  EXPECT_NE(msg.find("feature NIS 1.55 per dof"), std::string::npos) << msg;
  // Back to 1.3 per dof: between release (1.25) and threshold, the check keeps failing...
  for (; h == Health::kDegraded; t += kFrameDt) h = m.addFrame(frameAt(t, 1.3), &msg, &st);
  // ...until kDiverged, diverged_after_s after the first warning.
  EXPECT_EQ(h, Health::kDiverged);
  EXPECT_NEAR(t - kFrameDt - t_warn, o.diverged_after_s, 1e-9);
  EXPECT_NE(msg.find("health_diverged_after_s"), std::string::npos) << msg;
  // Below the release level the check recovers.
  m.reset();
  for (int i = 0; i < 30; ++i, t += kFrameDt) h = m.addFrame(frameAt(t, 2.0), &msg, &st);
  EXPECT_EQ(h, Health::kDegraded);
  for (int i = 0; i < 30; ++i, t += kFrameDt) h = m.addFrame(frameAt(t, 1.1), &msg, &st);
  EXPECT_EQ(h, Health::kOk) << msg;
  EXPECT_TRUE(msg.empty());
}

TEST(HealthMonitor, GateCheckNeedsEnoughFeaturesAndHoldsWithout) {
  HealthMonitorOptions o;  // 30 features for the nominal thresholds, 10 to judge at all
  HealthMonitor m(o);
  std::string msg;
  HealthStatistics st;
  double t = 0.0;
  auto few = [](double tt, int tested, int rejected) {
    FrameHealthInput in = frameAt(tt);
    in.gate_tested = tested;
    in.gate_rejected = rejected;
    in.gate_dof = 10 * tested;
    in.gate_nis = in.gate_dof;
    return in;
  };
  // Every feature rejected, but one every third frame: 7 in a window, not judged.
  for (int i = 0; i < 40; ++i, t += kFrameDt) ASSERT_EQ(m.addFrame(few(t, i % 3 == 0, i % 3 == 0), &msg, &st), Health::kOk) << msg;
  EXPECT_LT(st.gate_features, 10);
  EXPECT_DOUBLE_EQ(st.gate_reject_fraction, 1.0);
  // One feature per frame (20 in the window): the threshold is raised to 0.4 x 30 / 20 = 0.6.
  for (int i = 0; i < 40; ++i, t += kFrameDt) ASSERT_EQ(m.addFrame(few(t, 1, i % 2), &msg, &st), Health::kOk) << msg;
  EXPECT_EQ(st.gate_features, 20);
  EXPECT_DOUBLE_EQ(st.gate_reject_fraction, 0.5);  // above 0.4, below 0.6
  Health h = Health::kOk;
  for (int i = 0; i < 20 && h == Health::kOk; ++i, t += kFrameDt) h = m.addFrame(few(t, 1, 1), &msg, &st);
  ASSERT_EQ(h, Health::kDegraded);
  EXPECT_GT(st.gate_reject_fraction, 0.6);
  EXPECT_NE(msg.find("0.60 with 20 features"), std::string::npos) << msg;
  m.reset();
  // 5 of 8 rejected (62 %) with plenty of features: failing.
  h = Health::kOk;
  for (int i = 0; i < 20 && h == Health::kOk; ++i, t += kFrameDt) h = m.addFrame(frameAt(t, 1.0, 5), &msg, &st);
  ASSERT_EQ(h, Health::kDegraded);
  EXPECT_NE(msg.find("chi-square gate rejected"), std::string::npos) << msg;
  // No features at all (e.g. the camera covered): no evidence of recovery, the failure holds.
  for (int i = 0; i < 25; ++i, t += kFrameDt) {
    FrameHealthInput in = frameAt(t);
    in.gate_tested = in.gate_rejected = in.gate_dof = 0;
    in.gate_nis = 0.0;
    h = m.addFrame(in, &msg, &st);
  }
  EXPECT_EQ(h, Health::kDegraded);
  EXPECT_NE(msg.find("held: too few features"), std::string::npos) << msg;
  // Healthy features again: 1 of 8 rejected (12.5 %) is below the release level 0.2.
  for (int i = 0; i < 25; ++i, t += kFrameDt) h = m.addFrame(frameAt(t, 1.0, 1), &msg, &st);
  EXPECT_EQ(h, Health::kOk) << msg;
  // Disabled: statistics still computed, never flagged.
  o.enabled = false;
  HealthMonitor off(o);
  for (int i = 0; i < 60; ++i, t += kFrameDt) ASSERT_EQ(off.addFrame(frameAt(t, 5.0, 8), &msg, &st), Health::kOk);
  EXPECT_DOUBLE_EQ(st.gate_reject_fraction, 1.0);
}

TEST(HealthMonitor, PositionStdGrowthIsMeasuredOverItsWindow) {
  HealthMonitorOptions o;  // 0.1 m/s over 2 s
  HealthMonitor m(o);
  std::string msg;
  HealthStatistics st;
  double t = 0.0;
  Health h = Health::kOk;
  // Growing 0.05 m/s: fine, and the growth is only reported once the window is covered.
  for (int i = 0; i < 60; ++i, t += kFrameDt) {
    h = m.addFrame(frameAt(t, 1.0, 0, 0.05 + 0.05 * t), &msg, &st);
    if (i == 30) {
      EXPECT_FALSE(st.pos_growth_valid);
    }
  }
  EXPECT_EQ(h, Health::kOk);
  EXPECT_TRUE(st.pos_growth_valid);
  EXPECT_NEAR(st.pos_std_growth_m_s, 0.05, 1e-9);
  // Then 0.3 m/s (dead reckoning): the 2 s average crosses 0.1 m/s.
  const double t0 = t, s0 = 0.05 + 0.05 * t;
  for (int i = 0; i < 40 && h == Health::kOk; ++i, t += kFrameDt) h = m.addFrame(frameAt(t, 1.0, 0, s0 + 0.3 * (t - t0)), &msg, &st);
  EXPECT_EQ(h, Health::kDegraded);
  EXPECT_GT(st.pos_std_growth_m_s, 0.1);
  EXPECT_NE(msg.find("health_max_pos_std_growth_m_s"), std::string::npos) << msg;
}

// A frame-by-frame HealthMonitor::addFrame cost, against a back-end frame of ~1 ms.
TEST(HealthMonitor, CostPerFrameIsNegligible) {
  HealthMonitor m(HealthMonitorOptions{});
  std::string msg;
  HealthStatistics st;
  const int n = 200000;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) m.addFrame(frameAt(i * kFrameDt, 1.0 + 0.01 * (i % 7)), &msg, &st);
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
  std::printf("[health cost] HealthMonitor::addFrame: %.3f us per frame (window 1 s / 2 s at 20 Hz)\n", us);
  EXPECT_LT(us, 20.0);
}

namespace {

// --- End to end on the feature-level simulator -------------------------------------------------

struct RunSummary {
  double t_first_degraded = NAN, t_diverged = NAN;  // data time after the fault (clean: after the start)
  double imu_t_first_degraded = NAN, imu_t_diverged = NAN;
  double final_time_offset_s = 0.0;  // the t_d estimate at the end (a fault drags it)
  int degraded_frames = 0, diverged_frames = 0, frames = 0;
  bool degraded_before_fault = false, gap_between = false;
  std::string first_message, diverged_message;
  // Peaks where judged: raw statistics over >= min_gate_features features, and each statistic's
  // excess over its healthy value as a fraction of the excess its threshold in force allows (1 trips).
  double max_reject = 0.0, max_nis = 0.0, max_growth = 0.0;
  double max_reject_ratio = 0.0, max_nis_ratio = 0.0;
  double mean_total_ms = 0.0;                                 // back-end time per frame
  double max_pixel_noise_px = 0.0;                            // image noise in use (filter/pixel_noise.h)
};

// Initializes from the truth perturbed by the initial covariance (as support/sim_runner does), runs
// until kDiverged or the end of the data, and records the verdicts and the statistics' peaks.
RunSummary runMonitored(const SimData& d, const EstimatorOptions& eo, unsigned seed, double t_fault) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N01(0.0, 1.0);
  auto randn3 = [&]() { return Vec3(N01(rng), N01(rng), N01(rng)); };
  const SimInit init;
  Estimator est(eo);
  const double t0 = d.frames.front().t_s;
  ImuState x0 = truthAt(d, t0);
  x0.bg_rad_s.setZero();
  x0.ba_m_s2.setZero();
  x0.q_w_b = (Quaternion::exp(init.rot_std_rad * randn3()) * x0.q_w_b).normalized();
  x0.v_b_in_w += init.vel_std_m_s * randn3();
  x0.p_b_in_w += init.pos_std_m * randn3();
  Mat15 P0 = Mat15::Zero();
  P0.diagonal() << Vec3::Constant(init.rot_std_rad * init.rot_std_rad),
      Vec3::Constant(init.vel_std_m_s * init.vel_std_m_s), Vec3::Constant(init.pos_std_m * init.pos_std_m),
      Vec3::Constant(eo.static_init.bg_std_rad_s * eo.static_init.bg_std_rad_s),
      Vec3::Constant(eo.static_init.ba_std_m_s2 * eo.static_init.ba_std_m_s2);
  std::size_t i = 0;
  std::string w;
  auto feedImuUpTo = [&](double t) {
    while (i < d.imu.size() && (i == 0 || d.imu[i - 1].t_s < t)) est.addImu(d.imu[i++], &w);
  };
  feedImuUpTo(t0);
  RunSummary s;
  if (!est.initialize(x0, P0, &w)) {
    s.diverged_message = "initialize failed: " + w;
    return s;
  }
  const HealthMonitorOptions& h = eo.health_monitor;
  double sum_ms = 0.0;
  for (std::size_t f = 1; f < d.frames.size(); ++f) {
    // IMU ahead of the stamp: with t_d estimated a frame may need it up to stamp + t_d.
    feedImuUpTo(d.frames[f].t_s + (eo.estimate_time_offset ? eo.max_time_offset_s : 0.0));
    EstimatorOutput out;
    est.addFeatures(d.frames[f], &out, &w);
    const double t = out.frame_t_s - t_fault;
    ++s.frames;
    sum_ms += out.timings.total_ms;
    const HealthStatistics& st = out.health_stats;
    if (st.gate_features >= h.min_gate_features) {
      s.max_reject = std::max(s.max_reject, st.gate_reject_fraction);
      s.max_nis = std::max(s.max_nis, st.nis_per_dof);
    }
    if (st.gate_judged) {
      s.max_reject_ratio = std::max(s.max_reject_ratio, st.gate_reject_fraction / st.gate_reject_threshold);
      s.max_nis_ratio = std::max(s.max_nis_ratio, (st.nis_per_dof - 1.0) / (st.nis_threshold - 1.0));
    }
    if (st.pos_growth_valid) s.max_growth = std::max(s.max_growth, st.pos_std_growth_m_s);
    s.max_pixel_noise_px = std::max(s.max_pixel_noise_px, out.pixel_noise_px);
    if (out.health == Health::kDegraded) {
      ++s.degraded_frames;
      if (std::isnan(s.t_first_degraded)) {
        s.t_first_degraded = t;
        s.imu_t_first_degraded = out.state.t_s;
        s.first_message = out.health_message;
      }
      if (t < 0.0) s.degraded_before_fault = true;
    } else if (out.health == Health::kDiverged) {
      ++s.diverged_frames;
      s.t_diverged = t;
      s.imu_t_diverged = out.state.t_s;
      s.diverged_message = out.health_message;
      break;
    } else if (!std::isnan(s.t_first_degraded)) {
      s.gap_between = true;  // an OK frame between the first warning and kDiverged
    }
  }
  s.mean_total_ms = s.frames > 0 ? sum_ms / s.frames : 0.0;
  s.final_time_offset_s = est.filterState().time_offset_s;
  return s;
}

// Independent runs on both cores (the Estimator keeps no shared state), results in input order.
std::vector<RunSummary> runAll(const std::vector<std::function<RunSummary()>>& jobs) {
  std::vector<RunSummary> out(jobs.size());
  for (std::size_t k = 0; k < jobs.size(); k += 2) {
    auto second = k + 1 < jobs.size() ? std::async(std::launch::async, jobs[k + 1]) : std::future<RunSummary>();
    out[k] = jobs[k]();
    if (second.valid()) out[k + 1] = second.get();
  }
  return out;
}

// The camera turned on its mount from t_fault on: every later observation is seen through R (a
// rotation in the camera frame); the filter keeps its calibrated extrinsics.
void rotateCameraFrom(double t_fault, const Vec3& rotvec_in_c, SimData* d) {
  const Mat3 R = expSO3(rotvec_in_c);
  for (FeatureFrame& f : d->frames) {
    if (f.t_s < t_fault) continue;
    for (FeatureObservation& ob : f.features) {
      const Vec3 b = R * Vec3(ob.uv_norm.x(), ob.uv_norm.y(), 1.0);
      ob.uv_norm = b.head<2>() / b.z();
    }
  }
}

void scaleImuFrom(double t_fault, double gyro_scale, double accel_scale, SimData* d) {
  for (ImuSample& s : d->imu) {
    if (s.t_s < t_fault) continue;
    s.gyro_rad_s *= gyro_scale;
    s.accel_m_s2 *= accel_scale;
  }
}

struct Fault {
  const char* name;
  std::function<void(double, SimData*)> inject;
  double must_diverge_within_s;  // the requirement (3 s) or, for the weaker faults, the measured bound
  // The weakest fault may be absorbed (t_d and the extrinsics take part of it) at one phase: then it
  // must at least have raised the WARN, within 1 s.
  bool may_stay_degraded = false;
};

constexpr double kDegToRad = M_PI / 180.0;
constexpr int kFaultPhases = 4;          // a quarter of the 18 s yaw period apart
constexpr double kPhaseStepS = 4.5;
constexpr double kCleanBeforeFaultS = 5.0;
constexpr double kRunAfterFaultS = 7.5;

// Every simulated run follows the same sinusoid; what a fault does depends on the motion that
// follows it (a camera rotation error is nearly invisible while the platform barely turns), so each
// run starts the trajectory at another phase.
std::vector<RunSummary> runFault(const Fault& fault, bool monitor_enabled, int phases) {
  std::vector<std::function<RunSummary()>> jobs;
  for (int k = 0; k < phases; ++k) {
    jobs.push_back([&fault, monitor_enabled, k]() {
      FeatureSimOptions so;
      so.seed = 400 + k;
      so.t0_s = 1.0 + kPhaseStepS * k;  // the same 5 s of clean data before every fault
      so.duration_s = kCleanBeforeFaultS + kRunAfterFaultS;
      SimData d = simulate(so);
      const double t_fault = so.t0_s + kCleanBeforeFaultS;
      fault.inject(t_fault, &d);
      EstimatorOptions eo = defaultSimEstimatorOptions(so);
      eo.health_monitor.enabled = monitor_enabled;
      return runMonitored(d, eo, 4000 + k, t_fault);
    });
  }
  return runAll(jobs);
}

// Bounds from a sweep of 18 fault times, one per second of the 18 s yaw period (kPhaseStepS = 1,
// seeds 400-417, 5 s of clean data first), kDiverged after the fault:
//   camera tilted 8 deg     2.25-2.55 s at 18 of 18      accelerometer 1.05   2.15-2.45 s at 18 of 18
//   camera 8 deg, optical   2.15-2.65 s at 17, 3.85 s     gyroscope 1.10       2.05-2.95 s at 16, 3.55, 4.10 s
//   camera 5 deg, optical   2.05-2.50 s at 15, 6.30 s, 6.70 s, and not within 7.5 s once
// The slow ones are faults right before the yaw turns around: a camera rotation error, or a gyro
// scale error, is nearly invisible while the platform barely turns.
const std::vector<Fault>& faults() {
  static const std::vector<Fault> f = {
      // Required: within 3 s of data at every phase of the sweep.
      {"camera tilted 8 deg (about its x axis)",
       [](double t, SimData* d) { rotateCameraFrom(t, Vec3(8.0 * kDegToRad, 0.0, 0.0), d); }, 3.0},
      {"accelerometer scale 1.05", [](double t, SimData* d) { scaleImuFrom(t, 1.0, 1.05, d); }, 3.0},
      // Within 3 s at most phases (above), later when little rotation follows the fault.
      {"camera turned 8 deg about its optical axis",
       [](double t, SimData* d) { rotateCameraFrom(t, Vec3(0.0, 0.0, 8.0 * kDegToRad), d); }, 4.5},
      {"camera turned 5 deg about its optical axis",
       [](double t, SimData* d) { rotateCameraFrom(t, Vec3(0.0, 0.0, 5.0 * kDegToRad), d); }, 7.0, true},
      {"gyroscope scale 1.10", [](double t, SimData* d) { scaleImuFrom(t, 1.10, 1.0, d); }, 4.5},
  };
  return f;
}

}  // namespace

TEST(HealthMonitorSim, InjectedFaultsWarnThenDivergeWithinBound) {
  const double diverged_after_s = HealthMonitorOptions().diverged_after_s;
  for (const Fault& fault : faults()) {
    const std::vector<RunSummary> runs = runFault(fault, true, kFaultPhases);
    std::vector<double> warn, div;
    double nis = 0.0, reject = 0.0;
    int absorbed = 0;
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const RunSummary& s = runs[k];
      SCOPED_TRACE(std::string(fault.name) + ", phase " + std::to_string(k));
      std::printf("[fault]   %s, phase %zu: WARN after %.2f s, kDiverged after %.2f s; peak NIS %.2f per dof, "
                  "peak gate rejection %.2f; t_d estimate at the end %+.2f ms\n",
                  fault.name, k, s.t_first_degraded, s.t_diverged, s.max_nis, s.max_reject, 1e3 * s.final_time_offset_s);
      EXPECT_FALSE(s.degraded_before_fault) << s.first_message;
      if (fault.may_stay_degraded && std::isnan(s.t_diverged)) {
        EXPECT_LE(s.t_first_degraded, 1.0) << "neither kDiverged nor a WARN within 1 s of the fault";
        ++absorbed;
        continue;
      }
      EXPECT_LE(s.t_diverged, fault.must_diverge_within_s) << "kDiverged after the fault: never or too late";
      if (std::isnan(s.t_diverged)) continue;
      // kDiverged is the end of a warning that lasted diverged_after_s.
      EXPECT_FALSE(s.gap_between);
      // On the monitor's clock (the IMU's, stamp + t_d: the estimated t_d moves under a fault), at
      // the first frame once diverged_after_s have passed.
      const double degraded_for_s = s.imu_t_diverged - s.imu_t_first_degraded;
      EXPECT_GE(degraded_for_s, diverged_after_s - 1e-6);
      EXPECT_LT(degraded_for_s, diverged_after_s + 1.0 / FeatureSimOptions().cam_rate_hz);
      EXPECT_NE(s.diverged_message.find("(health_max_"), std::string::npos) << s.diverged_message;
      warn.push_back(s.t_first_degraded);
      div.push_back(s.t_diverged);
      nis = std::max(nis, s.max_nis);
      reject = std::max(reject, s.max_reject);
    }
    EXPECT_LE(absorbed, 1) << fault.name << ": kDiverged at most at one phase missing";
    if (!runs.empty()) std::printf("[fault]   e.g. \"%s\"\n", runs[0].diverged_message.c_str());
    if (warn.empty()) continue;
    std::printf("[fault] %-44s %zu phases: WARN after %.2f-%.2f s, kDiverged after %.2f-%.2f s of data; peak NIS %.2f "
                "per dof, peak gate rejection %.2f\n",
                fault.name, runs.size(), *std::min_element(warn.begin(), warn.end()),
                *std::max_element(warn.begin(), warn.end()), *std::min_element(div.begin(), div.end()),
                *std::max_element(div.begin(), div.end()), nis, reject);
  }
}

// The two required faults with the monitor off: the older checks (finite, PSD, speed, bias) report
// nothing for the 7.5 s after the fault although the statistics are far off; the monitor is what
// detects them.
TEST(HealthMonitorSim, WithoutTheMonitorTheFaultsGoUnnoticed) {
  for (std::size_t f = 0; f < 2; ++f) {
    const Fault& fault = faults()[f];
    const std::vector<RunSummary> runs = runFault(fault, false, 2);
    for (const RunSummary& s : runs) {
      SCOPED_TRACE(fault.name);
      EXPECT_EQ(s.degraded_frames + s.diverged_frames, 0) << s.diverged_message;
      EXPECT_GT(s.max_nis, HealthMonitorOptions().max_nis_per_dof);
    }
  }
}

TEST(HealthMonitorSim, CleanRunsOfEveryMotionAreNeverFlagged) {
  struct Motion {
    const char* name;
    double duration_s;
    std::function<void(FeatureSimOptions*)> set;
  };
  const std::vector<Motion> motions = {
      {"default", 60.0, [](FeatureSimOptions*) {}},
      {"slow (0.2x)", 60.0, [](FeatureSimOptions* o) {  // ~1 cm baselines per frame: scale weakly observable
         o->trajectory.omega_rad_s *= 0.2;
         o->trajectory.euler_omega_rad_s *= 0.2;
       }},
      {"fast (1.5x)", 30.0, [](FeatureSimOptions* o) {
         o->trajectory.omega_rad_s *= 1.5;
         o->trajectory.euler_omega_rad_s *= 1.5;
       }},
      {"yaw spin 0.5 rad/s", 30.0, [](FeatureSimOptions* o) { o->trajectory.yaw_rate_rad_s = 0.5; }},
      {"2 % outliers of 20 px", 30.0, [](FeatureSimOptions* o) { o->outlier_prob = 0.02; }},
  };
  const int seeds = 2;
  std::vector<std::function<RunSummary()>> jobs;
  for (const Motion& mo : motions)
    for (int k = 0; k < seeds; ++k)
      jobs.push_back([&mo, k]() {
        FeatureSimOptions so;
        so.seed = 500 + k;
        so.duration_s = mo.duration_s;
        mo.set(&so);
        const SimData d = simulate(so);
        return runMonitored(d, defaultSimEstimatorOptions(so), 5000 + k, d.frames.front().t_s);
      });
  const std::vector<RunSummary> runs = runAll(jobs);
  const HealthMonitorOptions h;
  double worst_gate = 0.0, worst_nis = 0.0, worst_growth = 0.0, ms = 0.0;
  for (std::size_t m = 0; m < motions.size(); ++m) {
    double reject = 0.0, nis = 0.0, growth = 0.0, gate_ratio = 0.0, nis_ratio = 0.0, noise_px = 0.0;
    for (int k = 0; k < seeds; ++k) {
      const RunSummary& s = runs[m * seeds + k];
      SCOPED_TRACE(std::string(motions[m].name) + ", seed " + std::to_string(500 + k));
      EXPECT_EQ(s.degraded_frames, 0) << s.first_message;
      EXPECT_EQ(s.diverged_frames, 0) << s.diverged_message;
      EXPECT_GE(s.frames, static_cast<int>(19.9 * motions[m].duration_s));
      reject = std::max(reject, s.max_reject);
      nis = std::max(nis, s.max_nis);
      growth = std::max(growth, s.max_growth);
      gate_ratio = std::max(gate_ratio, s.max_reject_ratio);
      nis_ratio = std::max(nis_ratio, s.max_nis_ratio);
      ms += s.mean_total_ms / runs.size();
      noise_px = std::max(noise_px, s.max_pixel_noise_px);
    }
    std::printf("[clean] %-22s %d seeds x %.0f s: peak gate rejection %.3f (threshold %.2f), peak NIS %.3f per dof "
                "(%.2f), peak position std growth %.4f m/s (%.2f); of the thresholds in force: gate %.2f, NIS %.2f; "
                "image noise up to %.2f px\n",
                motions[m].name, seeds, motions[m].duration_s, reject, h.max_gate_reject_fraction, nis,
                h.max_nis_per_dof, growth, h.max_pos_std_growth_m_s, gate_ratio, nis_ratio, noise_px);
    worst_gate = std::max(worst_gate, gate_ratio);
    worst_nis = std::max(worst_nis, nis_ratio);
    worst_growth = std::max(worst_growth, growth / h.max_pos_std_growth_m_s);
  }
  std::printf("[clean] worst fraction of the thresholds in force (1 trips): gate %.2f, NIS excess %.2f, position "
              "growth %.2f; back-end %.2f ms per frame on average\n",
              worst_gate, worst_nis, worst_growth, ms);
}
