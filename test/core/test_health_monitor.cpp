// Divergence monitor (filter/health_monitor.h): the checks and their hysteresis on synthetic
// statistics, then end to end on the feature-level simulator: faults injected mid-run (a camera
// rotated on its mount, an IMU scale error) must be reported kDegraded and then kDiverged within
// 3 s of data, and clean runs of every simulated motion must never be flagged.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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
  HealthMonitorOptions o;
  HealthMonitor m(o);
  std::string msg;
  HealthStatistics st;
  double t = 0.0;
  // Every feature rejected, but only 1 per frame: 20 in a window < min_gate_features 30, not judged.
  for (int i = 0; i < 40; ++i, t += kFrameDt) {
    FrameHealthInput in = frameAt(t);
    in.gate_tested = in.gate_rejected = 1;
    ASSERT_EQ(m.addFrame(in, &msg, &st), Health::kOk) << msg;
  }
  EXPECT_EQ(st.gate_features, 20);
  EXPECT_DOUBLE_EQ(st.gate_reject_fraction, 1.0);
  // 5 of 8 rejected (62 %) with plenty of features: failing.
  Health h = Health::kOk;
  for (int i = 0; i < 20 && h == Health::kOk; ++i, t += kFrameDt) h = m.addFrame(frameAt(t, 1.0, 5), &msg, &st);
  ASSERT_EQ(h, Health::kDegraded);
  EXPECT_NE(msg.find("chi-square gate rejected"), std::string::npos) << msg;
  // No features at all (e.g. the camera covered): no evidence of recovery, the failure holds.
  for (int i = 0; i < 10; ++i, t += kFrameDt) {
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
    if (i == 30) EXPECT_FALSE(st.pos_growth_valid);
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
  int degraded_frames = 0, diverged_frames = 0, frames = 0;
  bool degraded_before_fault = false, gap_between = false;
  std::string first_message, diverged_message;
  double max_reject = 0.0, max_nis = 0.0, max_growth = 0.0;  // peaks, where judged (the margins)
  double mean_total_ms = 0.0;                                 // back-end time per frame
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
      Vec3::Constant(eo.init_bg_std_rad_s * eo.init_bg_std_rad_s),
      Vec3::Constant(eo.init_ba_std_m_s2 * eo.init_ba_std_m_s2);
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
    feedImuUpTo(d.frames[f].t_s);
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
    if (st.pos_growth_valid) s.max_growth = std::max(s.max_growth, st.pos_std_growth_m_s);
    if (out.health == Health::kDegraded) {
      ++s.degraded_frames;
      if (std::isnan(s.t_first_degraded)) {
        s.t_first_degraded = t;
        s.first_message = out.health_message;
      }
      if (t < 0.0) s.degraded_before_fault = true;
    } else if (out.health == Health::kDiverged) {
      ++s.diverged_frames;
      s.t_diverged = t;
      s.diverged_message = out.health_message;
      break;
    } else if (!std::isnan(s.t_first_degraded)) {
      s.gap_between = true;  // an OK frame between the first warning and kDiverged
    }
  }
  s.mean_total_ms = s.frames > 0 ? sum_ms / s.frames : 0.0;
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

// Bounds from a sweep of 18 fault times, one per second of the yaw period (kPhaseStepS = 1,
// seeds 400-417): kDiverged after 2.05-2.65 s (camera 8 deg, optical axis), 2.15-2.45 s
// (accelerometer); 2.00-2.40 s at 16 of 18 phases but 5.70 and 6.35 s while the yaw turns around
// (camera 5 deg); 2.15-2.55 s at 16, 3.20 and 4.25 s (tilt 8 deg); 2.05-2.80 s at 15, 3.05, 3.55
// and 4.25 s (gyroscope 1.10).
const std::vector<Fault>& faults() {
  static const std::vector<Fault> f = {
      // Required: within 3 s of data at every phase.
      {"camera turned 8 deg about its optical axis",
       [](double t, SimData* d) { rotateCameraFrom(t, Vec3(0.0, 0.0, 8.0 * kDegToRad), d); }, 3.0},
      {"accelerometer scale 1.05", [](double t, SimData* d) { scaleImuFrom(t, 1.0, 1.05, d); }, 3.0},
      // Weaker: within 3 s at most phases, later when little rotation follows the fault.
      {"camera turned 5 deg about its optical axis",
       [](double t, SimData* d) { rotateCameraFrom(t, Vec3(0.0, 0.0, 5.0 * kDegToRad), d); }, 7.0},
      {"camera turned 8 deg about its x axis (tilt)",
       [](double t, SimData* d) { rotateCameraFrom(t, Vec3(8.0 * kDegToRad, 0.0, 0.0), d); }, 5.0},
      {"gyroscope scale 1.10", [](double t, SimData* d) { scaleImuFrom(t, 1.10, 1.0, d); }, 5.0},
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
    for (std::size_t k = 0; k < runs.size(); ++k) {
      const RunSummary& s = runs[k];
      SCOPED_TRACE(std::string(fault.name) + ", phase " + std::to_string(k));
      std::printf("[fault]   %s, phase %zu: WARN after %.2f s, kDiverged after %.2f s; peak NIS %.2f per dof, "
                  "peak gate rejection %.2f\n",
                  fault.name, k, s.t_first_degraded, s.t_diverged, s.max_nis, s.max_reject);
      EXPECT_FALSE(s.degraded_before_fault) << s.first_message;
      EXPECT_LE(s.t_diverged, fault.must_diverge_within_s) << "kDiverged after the fault: never or too late";
      if (std::isnan(s.t_diverged)) continue;
      // kDiverged is the end of a warning that lasted diverged_after_s.
      EXPECT_FALSE(s.gap_between);
      EXPECT_NEAR(s.t_diverged - s.t_first_degraded, diverged_after_s, 1e-3);
      EXPECT_NE(s.diverged_message.find("(health_max_"), std::string::npos) << s.diverged_message;
      warn.push_back(s.t_first_degraded);
      div.push_back(s.t_diverged);
      nis = std::max(nis, s.max_nis);
      reject = std::max(reject, s.max_reject);
    }
    if (!runs.empty()) std::printf("[fault]   e.g. \"%s\"\n", runs[0].diverged_message.c_str());
    if (warn.empty()) continue;
    std::printf("[fault] %-44s %zu phases: WARN after %.2f-%.2f s, kDiverged after %.2f-%.2f s of data; peak NIS %.2f "
                "per dof, peak gate rejection %.2f\n",
                fault.name, runs.size(), *std::min_element(warn.begin(), warn.end()),
                *std::max_element(warn.begin(), warn.end()), *std::min_element(div.begin(), div.end()),
                *std::max_element(div.begin(), div.end()), nis, reject);
  }
}

// The required faults with the monitor off: the older checks (finite, PSD, speed, bias) report
// nothing for the whole run although the statistics are far off; the monitor is what detects.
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
  double all_reject = 0.0, all_nis = 0.0, all_growth = 0.0, ms = 0.0;
  for (std::size_t m = 0; m < motions.size(); ++m) {
    double reject = 0.0, nis = 0.0, growth = 0.0;
    for (int k = 0; k < seeds; ++k) {
      const RunSummary& s = runs[m * seeds + k];
      SCOPED_TRACE(std::string(motions[m].name) + ", seed " + std::to_string(500 + k));
      EXPECT_EQ(s.degraded_frames, 0) << s.first_message;
      EXPECT_EQ(s.diverged_frames, 0) << s.diverged_message;
      EXPECT_GE(s.frames, static_cast<int>(19.9 * motions[m].duration_s));
      reject = std::max(reject, s.max_reject);
      nis = std::max(nis, s.max_nis);
      growth = std::max(growth, s.max_growth);
      ms += s.mean_total_ms / runs.size();
    }
    std::printf("[clean] %-22s %d seeds x %.0f s: peak gate rejection %.3f (threshold %.2f), peak NIS %.3f per dof "
                "(%.2f), peak position std growth %.4f m/s (%.2f)\n",
                motions[m].name, seeds, motions[m].duration_s, reject, h.max_gate_reject_fraction, nis,
                h.max_nis_per_dof, growth, h.max_pos_std_growth_m_s);
    all_reject = std::max(all_reject, reject);
    all_nis = std::max(all_nis, nis);
    all_growth = std::max(all_growth, growth);
  }
  std::printf("[clean] worst peak / threshold: gate %.2f, NIS excess over 1 %.2f, position growth %.2f; back-end "
              "%.2f ms per frame on average\n",
              all_reject / h.max_gate_reject_fraction, (all_nis - 1.0) / (h.max_nis_per_dof - 1.0),
              all_growth / h.max_pos_std_growth_m_s, ms);
}
