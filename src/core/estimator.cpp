#include "mono_msckf/core/estimator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "mono_msckf/core/estimator_options.h"
#include "mono_msckf/core/filter/augment.h"
#include "mono_msckf/core/filter/health.h"
#include "mono_msckf/core/filter/health_monitor.h"
#include "mono_msckf/core/filter/landmark_update.h"
#include "mono_msckf/core/filter/measurement.h"
#include "mono_msckf/core/filter/pixel_noise.h"
#include "mono_msckf/core/filter/triangulate.h"
#include "mono_msckf/core/filter/update.h"
#include "mono_msckf/core/filter/window.h"
#include "mono_msckf/core/filter/zero_velocity.h"
#include "mono_msckf/core/init/dynamic_init.h"
#include "mono_msckf/core/imu/imu_wait_queue.h"
#include "mono_msckf/core/init/static_init.h"

namespace mono_msckf {

const char* toString(InitMethod m) {
  switch (m) {
    case InitMethod::kNone: return "none";
    case InitMethod::kStillScene: return "still scene";
    case InitMethod::kMotion: return "motion";
  }
  return "?";
}

namespace {
using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
void setWarning(std::string* w, const std::string& msg) {
  if (w) *w = msg;
}
constexpr std::size_t kMaxOutputs = 50;

// The dynamic initializer's options with the facts it shares with the estimator taken from there.
DynamicInitOptions dynamicInitOptions(const EstimatorOptions& o) {
  DynamicInitOptions d = o.dynamic_init;
  d.focal_px = o.focal_length_px;
  d.imu_noise = o.propagator.noise;
  d.gravity_norm_m_s2 = o.propagator.gravity_in_w.norm();
  return d;
}
}  // namespace

struct Estimator::Impl {
  explicit Impl(const EstimatorOptions& o)
      : opt(o),
        propagator(o.propagator),
        imu(o.imu_buffer_capacity, o.max_abs_gyro_rad_s, o.max_abs_accel_m_s2),
        imu_noise(o.imu_noise),
        init(o.static_init, o.propagator.gravity_in_w),
        dynamic(dynamicInitOptions(o), o.extrinsics),
        features(o.max_map_features),
        chi2(0.95, 4 * o.window.max_clones + 8),
        noise(o.pixel_noise, std::pow(o.pixelToNormalized(o.pixel_noise_std_px), 2), o.focal_length_px),
        monitor(o.health_monitor),
        pending(o.max_pending_frames, o.max_frame_imu_wait_s) {
    tri = o.triangulation;
    tri.focal_px = o.focal_length_px;
    resetState();
  }

  void resetState() {
    noise.reset();  // a new start begins at the configured noise again
    upd.sigma2 = noise.sigma2();
    imu.clear();
    imu_noise.reset();
    meter_fed_t = -1e300;
    propagator.setNoise(opt.propagator.noise);
    init.reset();
    features.clear();
    pending.clear();
    outputs.clear();
    monitor.reset();
    state = FilterState();
    state.estimate_extrinsics = opt.estimate_extrinsics;
    state.estimate_time_offset = opt.estimate_time_offset;
    state.use_fej = opt.use_fej;
    state.extrinsics = opt.extrinsics;
    state.camera = opt.camera;
    state.estimate_intrinsics = opt.intrinsicsEstimated();
    initialized = false;
    diverged = false;
    was_degraded = false;
    last_frame_t = -1e300;
    next_clone_id = 0;
    last_wait_log_t = -1e300;
    dynamic_window.clear();
    dynamic_window_s = dynamic.options().window_duration_s;
    last_dynamic_try_t = -1e300;
    dynamic_why.clear();
  }

  // Full covariance from the IMU block and the extrinsic prior; no clones.
  void startFilter(const ImuState& x, const Mat15& P_imu) {
    state.imu = x;
    state.v_fej = x.v_b_in_w;
    state.p_fej = x.p_b_in_w;
    state.clones.clear();
    state.landmarks.clear();
    state.time_offset_s = 0.0;
    state.P = Eigen::MatrixXd::Zero(state.cloneStart(), state.cloneStart());
    state.P.topLeftCorner<15, 15>() = P_imu;
    if (state.estimate_extrinsics) {
      state.P.block<3, 3>(15, 15) = Mat3::Identity() * opt.extrinsic_rot_std_rad * opt.extrinsic_rot_std_rad;
      state.P.block<3, 3>(18, 18) = Mat3::Identity() * opt.extrinsic_pos_std_m * opt.extrinsic_pos_std_m;
    }
    if (state.estimate_intrinsics) {
      const int n = state.intrinsicDim();
      state.P.block(state.intrinsicIndex(), state.intrinsicIndex(), n, n) = intrinsicsPrior().asDiagonal();
    }
    if (state.estimate_time_offset) {
      const int i = state.timeOffsetIndex();
      state.P(i, i) = opt.time_offset_std_s * opt.time_offset_std_s;
    }
    features.clear();
    monitor.reset();
    zupt_refused_in_row = 0;
    initialized = true;
    diverged = false;
    was_degraded = false;
    fast = x;
  }

  // Prior variances of the intrinsics (the first state.intrinsicDim() entries of theta).
  Eigen::VectorXd intrinsicsPrior() const {
    const double f2 = opt.intrinsics_focal_std_px * opt.intrinsics_focal_std_px;
    const double c2 = opt.intrinsics_center_std_px * opt.intrinsics_center_std_px;
    const double k2 = opt.intrinsics_radial_std * opt.intrinsics_radial_std;
    const double p2 = opt.intrinsics_tangential_std * opt.intrinsics_tangential_std;
    CameraParameters var;
    var << f2, f2, c2, c2, k2, k2, k2, k2;
    if (state.camera.model() == DistortionModel::kRadTan) var.tail<2>().setConstant(p2);
    return var.head(state.intrinsicDim());
  }

  void fillOutput(EstimatorOutput* out) const {
    out->initialized = initialized;
    out->camera_parameters = state.camera.parameters();
    out->camera_parameters_std.setZero();
    out->intrinsics_resets = intrinsics_resets;
    if (initialized && state.estimate_intrinsics && state.consistent())
      out->camera_parameters_std.head(state.intrinsicDim()) =
          state.P.diagonal().segment(state.intrinsicIndex(), state.intrinsicDim()).cwiseMax(0.0).cwiseSqrt();
    out->state = state.imu;
    out->extrinsics = state.extrinsics;
    if (initialized && state.estimate_extrinsics && state.consistent())
      out->P_extrinsics = state.P.block<6, 6>(state.extrinsicIndex(), state.extrinsicIndex());
    else
      out->P_extrinsics.setZero();
    out->time_offset_s = state.time_offset_s;
    out->time_offset_std_s = 0.0;
    out->time_offset_resets = time_offset_resets;
    if (initialized && state.estimate_time_offset && state.consistent()) {
      const int i = state.timeOffsetIndex();
      out->time_offset_std_s = std::sqrt(std::max(0.0, state.P(i, i)));
    }
    if (initialized && state.P.rows() >= 15) out->P_imu = state.P.topLeftCorner<15, 15>();
    else out->P_imu.setZero();
    out->clones = static_cast<int>(state.clones.size());
    out->pixel_noise_px = noise.sigmaPx();
    out->imu_noise = propagator.options().noise;
  }

  // The meter takes the buffered IMU up to t_s only: its reading at a frame must not depend on how
  // far the IMU stream has run ahead of the images (the nodelet and the offline runner: one run).
  void feedImuNoiseMeter(double t_s) {
    const std::deque<ImuSample>& s = imu.samples();
    auto it = std::upper_bound(s.begin(), s.end(), meter_fed_t,
                               [](double t, const ImuSample& x) { return t < x.t_s; });
    for (; it != s.end() && it->t_s <= t_s; ++it) {
      imu_noise.add(*it);
      meter_fed_t = it->t_s;
    }
  }
  bool processFrame(const FeatureFrame& f, EstimatorOutput* out, std::string* warning);
  bool processBeforeInit(const FeatureFrame& f, EstimatorOutput* out, std::string* warning);
  bool tryStaticInit(const FeatureFrame& f, StillStatus st, EstimatorOutput* out, std::string* why);
  bool tryDynamicInit(const FeatureFrame& f, EstimatorOutput* out);
  // window (a start from motion that keeps its keyframes): they become the first clones.
  void startAtFrame(const FeatureFrame& f, const ImuState& x, const Mat15& P, InitMethod method,
                    const std::string& message, EstimatorOutput* out, const DynamicInitResult* window = nullptr);
  void addWindowClones(const DynamicInitResult& r, const FeatureFrame& f);
  void updateWithTracks(EstimatorOutput* out);
  // Landmarks the frame does not continue are marginalized; the frame's observations of the others
  // go to landmark_obs; returns the rest, for the feature map.
  const FeatureFrame& separateLandmarkObservations(const FeatureFrame& f, EstimatorOutput* out);
  // The random walk of slam_point_drift_px: each landmark's variance grows by (drift / f * distance)^2
  // per frame, distance from the newest camera.
  void addLandmarkDrift();
  // Normalized observation z of o under the filter's current calibration; false if it cannot be undistorted.
  bool observationUnderFilterCalibration(const Eigen::Vector2d& uv, const Eigen::Vector2d& px, Eigen::Vector2d* z) const;
  // Observations of the landmarks in the newest clone, gated, appended to *accepted; landmarks that
  // fail are marginalized after the update (their indices go to *drop).
  void addLandmarkObservations(std::vector<ProjectedFeature>* accepted, std::vector<int>* drop, EstimatorOutput* out);
  void augmentAtImageTime();
  bool keepTimeOffsetPlausible(std::string* warning);
  bool keepIntrinsicsPlausible(std::string* warning);
  std::string implausibleIntrinsics() const;
  // Forgets what the filter learnt about state columns [i, i + var.size()): their correlations go
  // (a block-diagonal split of a PSD matrix stays PSD) and their prior variances return.
  void restorePrior(int i, const Eigen::VectorXd& var);
  // IMU time of a frame: its stamp (already shifted by the configured timeshift) plus t_d.
  double imuTime(const FeatureFrame& f) const { return f.t_s + state.time_offset_s; }
  // Processes the queued frames the IMU now covers; drops those that waited too long (*warning).
  void drainPending(std::string* warning);
  Health monitorHealth(const EstimatorOutput& out, std::string* message, HealthStatistics* stats);

  EstimatorOptions opt;
  ImuPropagator propagator;
  ImuBuffer imu;
  ImuNoiseMeter imu_noise;  // the propagator's densities follow it frame by frame
  double meter_fed_t = -1e300;  // the newest sample it has taken
  StaticInitializer init;
  DynamicInitializer dynamic;
  std::deque<FeatureFrame> dynamic_window;  // the frames of the last dynamic_init.max_window_s
  double dynamic_window_s = 0.0;            // the span the next attempt takes (grows on gentle motion)
  double last_dynamic_try_t = -1e300;
  std::string dynamic_why;                  // why the last dynamic attempt (or its wait) failed
  FeatureMap features;
  Chi2Table chi2;
  TriangulationOptions tri;
  PixelNoiseAdapter noise;     // upd.sigma2 follows it frame by frame (filter/pixel_noise.h)
  UpdateOptions upd;
  HealthMonitor monitor;
  FilterState state;
  ImuState fast;  // IMU-rate propagated state
  bool initialized = false;
  bool diverged = false;
  bool was_degraded = false;  // the previous frame was kDegraded (warn once per episode)
  double last_frame_t = -1e300;
  std::uint64_t next_clone_id = 0;
  double last_wait_log_t = -1e300;
  int time_offset_resets = 0;
  int intrinsics_resets = 0;
  double last_intrinsics_warn_t = -1e300;
  int zupt_refused_in_row = 0;  // still frames whose zero-velocity update the gate refused, in a row
  ImuWaitQueue<FeatureFrame> pending;
  std::deque<EstimatorOutput> outputs;
  std::unordered_map<std::uint64_t, FeatureObservation> landmark_obs;  // this frame's, by track id
  FeatureFrame tracks_frame;  // this frame without the landmark observations
};

void Estimator::Impl::startAtFrame(const FeatureFrame& f, const ImuState& x, const Mat15& P, InitMethod method,
                                   const std::string& message, EstimatorOutput* out, const DynamicInitResult* window) {
  startFilter(x, P);
  if (window && window->P_window.rows() > 15) addWindowClones(*window, f);
  augmentAtImageTime();
  features.addFrame(next_clone_id, f);
  ++next_clone_id;
  dynamic_window.clear();
  out->just_initialized = true;
  out->init_method = method;
  out->health = Health::kOk;
  out->health_message = message;
  fillOutput(out);
}

void Estimator::Impl::addWindowClones(const DynamicInitResult& r, const FeatureFrame& f) {
  const int n_old = static_cast<int>(r.window_states.size()) - 1;
  const int w = 6 * n_old;
  if (n_old < 1 || r.P_window.rows() != 15 + w || r.P_window.cols() != 15 + w) return;
  // The covariance: the filter's (IMU block from the window, calibration priors) beside the
  // window's clone blocks and their correlation with the IMU state.
  const int c0 = state.cloneStart();
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(c0 + w, c0 + w);
  P.topLeftCorner(c0, c0) = state.P;
  P.block(0, c0, 15, w) = r.P_window.topRightCorner(15, w);
  P.block(c0, 0, w, 15) = r.P_window.bottomLeftCorner(w, 15);
  P.bottomRightCorner(w, w) = r.P_window.bottomRightCorner(w, w);
  state.P = P;
  // The tracks seen in f go on: their keyframe observations join the feature map at the clones
  // (the window's covariance left their information out). The others are spent.
  std::unordered_set<std::uint64_t> live;
  for (const FeatureObservation& o : f.features) live.insert(o.id);
  for (int k = 0; k < n_old; ++k) {
    const ImuState& x = r.window_states[k];
    Clone c;
    c.id = next_clone_id++;
    c.t_s = x.t_s;
    c.q_w_b = c.q_w_b_fej = x.q_w_b;
    c.p_b_in_w = c.p_b_in_w_fej = x.p_b_in_w;
    state.clones.push_back(c);
    FeatureFrame seen;
    seen.t_s = x.t_s;
    for (const FeatureFrame& kf : dynamic_window) {
      if (kf.t_s != x.t_s) continue;
      for (const FeatureObservation& o : kf.features)
        if (live.count(o.id)) seen.features.push_back(o);
      break;
    }
    features.addFrame(c.id, seen);
  }
}

bool Estimator::Impl::tryStaticInit(const FeatureFrame& f, StillStatus st, EstimatorOutput* out, std::string* why) {
  if (!init.stillLongEnough()) {
    *why = std::string("scene: ") + toString(st) + ", still frames " + std::to_string(init.stillFrames()) + "/" +
           std::to_string(opt.static_init.min_frames);
    return false;
  }
  StaticInitResult r;
  if (!init.initialize(imu, f.t_s, &r, why)) return false;  // IMU missing or not still: keep counting
  std::ostringstream os;
  os << "initialized from " << r.imu_samples << " still IMU samples over " << (f.t_s - r.still_start_s)
     << " s; gyro bias " << r.state.bg_rad_s.transpose() << " rad/s; accel std " << r.accel_std_m_s2.transpose()
     << " m/s^2";
  startAtFrame(f, r.state, r.P, InitMethod::kStillScene, os.str(), out);
  return true;
}

bool Estimator::Impl::tryDynamicInit(const FeatureFrame& f, EstimatorOutput* out) {
  const DynamicInitOptions& d = dynamic.options();
  dynamic_window.push_back(f);
  // Frames are kept for the longest window an attempt may take (gentle motion, below).
  while (f.t_s - dynamic_window.front().t_s > d.max_window_s + 1e-6) dynamic_window.pop_front();
  const double span = std::min(f.t_s - dynamic_window.front().t_s, dynamic_window_s);
  if (span < d.min_window_s) {
    std::ostringstream os;
    os << "dynamic init: window " << span << " s < " << d.min_window_s << " s";
    dynamic_why = os.str();
    return false;
  }
  // A scene turning still is the static initializer's until it has had still_min_frames to decide.
  if (opt.init_mode == InitMode::kAuto && init.stillFrames() > 1 && !init.stillLongEnough()) {
    dynamic_why = "dynamic init: scene still, left to the static initializer";
    return false;
  }
  if (f.t_s - last_dynamic_try_t < opt.dynamic_retry_s) return false;  // keeps the last reason
  last_dynamic_try_t = f.t_s;
  std::vector<FeatureFrame> window;
  for (const FeatureFrame& w : dynamic_window)
    if (f.t_s - w.t_s <= dynamic_window_s + 1e-6) window.push_back(w);
  DynamicInitResult r;
  const auto t0 = Clock::now();
  dynamic.setImuNoise(imu_noise.inUse(opt.propagator.noise));
  const bool ok = dynamic.tryInitialize(window, imu, &r, &dynamic_why, dynamic_window_s);
  out->timings.dynamic_init_ms = msSince(t0);
  if (!ok) {
    // Too little acceleration for the scale: the next attempt looks further back (more motion),
    // up to max_window_s; any other refusal starts again from the normal window.
    dynamic_window_s = dynamic.refusedForExcitation(r) ? std::min(d.max_window_s, dynamic_window_s + opt.dynamic_retry_s)
                                                       : d.window_duration_s;
    return false;
  }
  dynamic_window_s = d.window_duration_s;
  std::ostringstream os;
  os << "initialized from motion over " << span << " s: " << r.keyframes << " keyframes, " << r.landmarks
     << " landmarks, scale std " << 100.0 * r.scale_rel_std << " %, reprojection rms " << r.reproj_rms_px
     << " px, gyro bias " << r.state.bg_rad_s.transpose() << " rad/s, speed " << r.state.v_b_in_w.norm() << " m/s";
  if (r.P_window.rows() > 15) os << "; " << r.window_states.size() - 1 << " keyframes kept as clones";
  startAtFrame(f, r.state, r.P, InitMethod::kMotion, os.str(), out, &r);
  out->init_window = r.window_states;
  return true;
}

bool Estimator::Impl::processBeforeInit(const FeatureFrame& f, EstimatorOutput* out, std::string* warning) {
  const StillStatus st = init.addFrame(f);
  std::string why;
  if (opt.init_mode != InitMode::kDynamic && tryStaticInit(f, st, out, &why)) return true;
  if (opt.init_mode != InitMode::kStatic && tryDynamicInit(f, out)) return true;
  out->health = Health::kNotInitialized;
  switch (opt.init_mode) {
    case InitMode::kStatic: out->health_message = "waiting for a still scene (" + why + ")"; break;
    case InitMode::kDynamic: out->health_message = "waiting for motion to initialize from (" + dynamic_why + ")"; break;
    case InitMode::kAuto:
      out->health_message = "waiting for a still scene (" + why + ") or motion (" + dynamic_why + ")";
      break;
  }
  if (f.t_s - last_wait_log_t >= opt.waiting_log_period_s) {
    last_wait_log_t = f.t_s;
    setWarning(warning, out->health_message);
  }
  fillOutput(out);
  return true;
}

bool Estimator::Impl::observationUnderFilterCalibration(const Eigen::Vector2d& uv, const Eigen::Vector2d& px,
                                                        Eigen::Vector2d* z) const {
  *z = uv;
  // The front-end undistorted with the configured calibration; the filter's may have moved.
  return !state.estimate_intrinsics || state.camera.undistortNear(px, uv, z);
}

const FeatureFrame& Estimator::Impl::separateLandmarkObservations(const FeatureFrame& f, EstimatorOutput* out) {
  landmark_obs.clear();
  if (state.landmarks.empty()) return f;
  tracks_frame = f;
  tracks_frame.features.clear();
  for (const FeatureObservation& o : f.features) {
    if (state.findLandmark(o.id) < 0) tracks_frame.features.push_back(o);
    else if (o.uv_norm.allFinite()) landmark_obs.emplace(o.id, o);  // a duplicate id keeps the first
  }
  std::vector<int> ended;  // tracks that ended: their information stays in the other states
  for (int k = 0; k < static_cast<int>(state.landmarks.size()); ++k)
    if (!landmark_obs.count(state.landmarks[k].id)) ended.push_back(k);
  removeLandmarks(ended, &state);
  out->slam_dropped += static_cast<int>(ended.size());
  return tracks_frame;
}

void Estimator::Impl::addLandmarkDrift() {
  if (!(opt.slam_point_drift_px > 0.0) || state.landmarks.empty()) return;
  const Vec3 p_cam = cameraPose(state.clones.back(), state.extrinsics).p_c_in_w;
  const double angle = opt.pixelToNormalized(opt.slam_point_drift_px);
  for (int k = 0; k < static_cast<int>(state.landmarks.size()); ++k) {
    const double s = angle * (state.landmarks[k].p_in_w - p_cam).norm();
    const int i = state.landmarkIndex(k);
    state.P.block<3, 3>(i, i).diagonal().array() += s * s;
  }
}

void Estimator::Impl::addLandmarkObservations(std::vector<ProjectedFeature>* accepted, std::vector<int>* drop,
                                              EstimatorOutput* out) {
  const int newest = static_cast<int>(state.clones.size()) - 1;
  ProjectedFeature pf;
  for (int k = 0; k < static_cast<int>(state.landmarks.size()); ++k) {
    const auto it = landmark_obs.find(state.landmarks[k].id);
    if (it == landmark_obs.end()) continue;
    Eigen::Vector2d z;
    const bool built = observationUnderFilterCalibration(it->second.uv_norm, it->second.px.cast<double>(), &z) &&
                       buildLandmarkObservation(state, k, newest, z, &pf);
    const bool ok = built && passesGate(state, upd.sigma2, opt.chi2_multiplier, chi2, &pf);
    if (built && std::isfinite(pf.gamma)) {  // the divergence monitor's evidence too
      ++out->gate_tested;
      // Capped at the gate: an MSCKF feature's outlier observation fails its triangulation before
      // any gate, a landmark's reaches it, and one 20 px outlier would dominate the window's NIS.
      const double cap = opt.chi2_multiplier * chi2(2);
      noise.addFeature(pf.gamma, 2, upd.sigma2, cap);
      out->gate_nis += std::min(pf.gamma, cap);
      out->gate_dof += static_cast<int>(pf.r.size());
    }
    if (ok) {
      accepted->push_back(pf);
      ++out->slam_updates;
    } else {
      drop->push_back(k);
    }
  }
}

void Estimator::Impl::updateWithTracks(EstimatorOutput* out) {
  struct NewLandmark {
    std::uint64_t id;
    Vec3 p_in_w;
    LandmarkInit init;
    FeatureObservation newest;
  };
  static thread_local std::vector<UpdateCandidate> cands;
  static thread_local std::vector<ProjectedFeature> accepted;
  static thread_local std::vector<CameraPose> cams;
  static thread_local std::vector<Eigen::Vector2d> uv;
  static thread_local std::vector<int> idx;
  static thread_local std::vector<NewLandmark> created;
  static thread_local std::vector<int> drop;
  features.selectCandidates(opt.min_track_length, opt.max_track_length, &cands);
  accepted.clear();
  created.clear();
  drop.clear();
  const auto t_tri = Clock::now();
  double tri_ms = 0.0;
  // Camera poses of every clone once per frame.
  std::vector<CameraPose> clone_cams(state.clones.size());
  for (std::size_t k = 0; k < state.clones.size(); ++k) clone_cams[k] = cameraPose(state.clones[k], state.extrinsics);
  int used = 0, used_tracked = 0;
  ProjectedFeature pf;
  LandmarkInit init;
  for (const UpdateCandidate& c : cands) {
    const FeatureTrack* t = features.find(c.id);
    bool ok = false, to_landmark = false;
    const bool budget = used < opt.max_features_per_update &&
                        (c.lost || used_tracked < opt.max_tracked_features_per_update);
    if (t != nullptr && budget) {
      const std::size_t n_use = c.lost ? t->clone_ids.size() : t->clone_ids.size() - 1;
      cams.clear();
      uv.clear();
      idx.clear();
      for (std::size_t i = 0; i < n_use; ++i) {
        const int k = state.findClone(t->clone_ids[i]);
        Eigen::Vector2d z;
        if (k < 0 || !observationUnderFilterCalibration(t->uv[i], t->px[i], &z)) continue;
        idx.push_back(k);
        cams.push_back(clone_cams[k]);
        uv.push_back(z);
      }
      if (static_cast<int>(idx.size()) >= opt.min_track_length) {
        ++out->candidates;
        TriangulationOutput to;
        const auto t0 = Clock::now();
        const TriangulationResult tr = triangulate(cams, uv, tri, &to);
        tri_ms += msSince(t0);
        if (tr == TriangulationResult::kOk) {
          ok = true;  // triangulated: the track is consumed whether or not it passes the gate
          // A track that goes on may become a SLAM feature while there is room.
          const bool may_persist =
              !c.lost && static_cast<int>(state.landmarks.size() + created.size()) < opt.max_slam_features;
          const bool built = buildProjectedFeature(state, idx, uv, to.p_in_w, &pf, may_persist ? &init : nullptr);
          const bool pass = built && passesGate(state, upd.sigma2, opt.chi2_multiplier, chi2, &pf);
          // The divergence monitor's and the noise adapter's evidence, pass or fail: a noise too
          // small shows in the features it makes the gate refuse.
          if (built && std::isfinite(pf.gamma)) {
            const int rows = static_cast<int>(pf.r.size());
            const double gate = opt.chi2_multiplier * chi2(rows);
            noise.addFeature(pf.gamma, rows, upd.sigma2, gate);
            ++out->gate_tested;
            out->gate_nis += std::min(pf.gamma, kFeatureNisCapTimesGate * gate);
            out->gate_dof += rows;
          }
          if (pass) {
            accepted.push_back(pf);
            out->points_in_w.push_back(to.p_in_w);
            ++used;
            if (!c.lost) ++used_tracked;
            if (may_persist) {
              FeatureObservation newest;
              newest.id = c.id;
              newest.uv_norm = t->uv.back();
              newest.px = t->px.back().cast<float>();
              created.push_back(NewLandmark{c.id, to.p_in_w, init, newest});
              to_landmark = true;
            }
          } else {
            ++out->rejected_gate;
          }
        } else {
          ++out->rejected_triangulation;
          if (tr == TriangulationResult::kSmallParallax) ++out->rejected_parallax;
        }
      }
    }
    if (to_landmark) features.erase(c.id);  // its newest observation updates the landmark below
    else features.finish(c, ok);
  }
  const CameraPose newest_cam = clone_cams.back();
  // New landmarks from the state before this update (their nullspace rows are in `accepted`);
  // each insertion moves the clone columns, which the systems built so far refer to.
  for (std::size_t j = 0; j < created.size(); ++j) {
    const int at = state.cloneStart();
    if (!initializeLandmark(created[j].id, created[j].p_in_w, created[j].init, upd.sigma2, newest_cam.p_c_in_w,
                            opt.slam_max_relative_std, &state))
      continue;
    for (ProjectedFeature& a : accepted) shiftColumns(at, 3, &a.blocks);
    for (std::size_t i = j + 1; i < created.size(); ++i) shiftColumns(at, 3, &created[i].init.blocks);
    landmark_obs[created[j].id] = created[j].newest;
    ++out->slam_created;
  }
  addLandmarkObservations(&accepted, &drop, out);
  const double build_ms = msSince(t_tri) - tri_ms;
  out->timings.triangulate_ms = tri_ms;
  const auto t_up = Clock::now();
  UpdateStats stats;
  if (!accepted.empty()) ekfUpdate(accepted, upd, &state, &stats);
  noise.update();  // this frame's features set the next frame's noise
  upd.sigma2 = noise.sigma2();
  removeLandmarks(drop, &state);
  out->slam_dropped += static_cast<int>(drop.size());
  out->slam_features = static_cast<int>(state.landmarks.size());
  out->timings.update_ms = msSince(t_up) + build_ms;  // Jacobians, nullspace, gate, QR, EKF
  out->features_used = static_cast<int>(accepted.size()) - out->slam_updates;
}

Health Estimator::Impl::monitorHealth(const EstimatorOutput& out, std::string* message, HealthStatistics* stats) {
  FrameHealthInput in;
  in.t_s = state.imu.t_s;
  in.gate_tested = out.gate_tested;
  // Every gate-passing feature and landmark observation is used.
  in.gate_rejected = out.gate_tested - out.features_used - out.slam_updates;
  in.gate_nis = out.gate_nis;
  in.gate_dof = out.gate_dof;
  in.pos_std_m = std::sqrt(std::max(0.0, state.P.block<3, 3>(6, 6).trace()));
  return monitor.addFrame(in, message, stats);
}

bool Estimator::Impl::processFrame(const FeatureFrame& f, EstimatorOutput* out, std::string* warning) {
  *out = EstimatorOutput();
  out->frame_t_s = f.t_s;
  out->frame_processed = true;
  feedImuNoiseMeter(imuTime(f));
  if (!initialized) return processBeforeInit(f, out, warning);
  if (diverged) {
    out->health = Health::kDiverged;
    out->health_message = "diverged: reset() required";
    fillOutput(out);
    return false;
  }
  const auto t_total = Clock::now();
  auto t0 = Clock::now();
  std::string why;
  propagator.setNoise(imu_noise.inUse(opt.propagator.noise));
  if (!propagateTo(propagator, imu, imuTime(f), &state, &why)) {
    // The state cannot move past an IMU gap: the filter has lost track of time.
    diverged = true;
    out->health = Health::kDiverged;
    out->health_message = "propagation failed: " + why;
    setWarning(warning, out->health_message);
    fillOutput(out);
    return false;
  }
  if (!why.empty()) setWarning(warning, why);
  out->timings.propagate_ms = msSince(t0);

  t0 = Clock::now();
  augmentAtImageTime();
  features.addFrame(next_clone_id, separateLandmarkObservations(f, out));
  addLandmarkDrift();
  ++next_clone_id;
  out->timings.augment_ms = msSince(t0);

  updateWithTracks(out);
  keepTimeOffsetPlausible(warning);
  keepIntrinsicsPlausible(warning);
  if (frameLooksStill(f, opt.zupt)) {
    t0 = Clock::now();
    const ZuptResult z = zeroVelocityUpdate(opt.zupt, chi2, &state, zupt_refused_in_row >= opt.zupt.persist_frames);
    out->zupt_applied = z == ZuptResult::kApplied || z == ZuptResult::kAppliedSoftened;
    zupt_refused_in_row = z == ZuptResult::kRejectedByGate ? zupt_refused_in_row + 1 : 0;
    out->timings.update_ms += msSince(t0);
  } else {
    zupt_refused_in_row = 0;
  }

  t0 = Clock::now();
  for (int k = selectCloneToRemove(state, opt.window); k >= 0; k = selectCloneToRemove(state, opt.window)) {
    features.removeClone(state.clones[k].id);
    removeClone(k, &state);
  }
  out->timings.prune_ms = msSince(t0);

  std::string msg;
  out->health = checkHealth(state, opt.health_limits, &msg, next_clone_id % static_cast<std::uint64_t>(opt.psd_check_period_frames) == 0);
  // Sane numbers: are they still consistent with the measurements?
  if (out->health == Health::kOk) out->health = monitorHealth(*out, &msg, &out->health_stats);
  out->health_message = msg;
  if (out->health == Health::kDiverged) {
    diverged = true;
    setWarning(warning, "filter diverged: " + msg);
  } else if (out->health == Health::kDegraded && !was_degraded) {
    setWarning(warning, "filter " + msg);  // once per episode: every output carries the message
  }
  was_degraded = out->health == Health::kDegraded;
  imu.dropBefore(state.imu.t_s);
  fast = state.imu;
  // Bring the IMU-rate state up to the newest buffered sample.
  if (!imu.empty() && imu.back().t_s > fast.t_s) {
    std::vector<ImuSample> s;
    if (imu.between(fast.t_s, imu.back().t_s, &s))
      for (std::size_t k = 0; k + 1 < s.size(); ++k) propagator.propagate(s[k], s[k + 1], &fast, nullptr, nullptr);
  }
  out->timings.total_ms = msSince(t_total);
  fillOutput(out);
  return out->health != Health::kDiverged;
}

void Estimator::Impl::augmentAtImageTime() {
  Vec3 omega_b = Vec3::Zero();
  ImuSample at;
  if (state.estimate_time_offset && imu.interpolate(state.imu.t_s, &at)) omega_b = at.gyro_rad_s - state.imu.bg_rad_s;
  augmentClone(next_clone_id, &state, omega_b);
}

void Estimator::Impl::restorePrior(int i, const Eigen::VectorXd& var) {
  const int n = static_cast<int>(var.size());
  state.P.middleRows(i, n).setZero();
  state.P.middleCols(i, n).setZero();
  state.P.block(i, i, n, n) = var.asDiagonal();
}

bool Estimator::Impl::keepTimeOffsetPlausible(std::string* warning) {
  if (!state.estimate_time_offset || std::fabs(state.time_offset_s) <= opt.max_time_offset_s) return true;
  std::ostringstream os;
  os << "time offset estimate " << 1e3 * state.time_offset_s << " ms is beyond max_time_offset_s ("
     << 1e3 * opt.max_time_offset_s << " ms): reset to 0 (the configured timeshift), its prior restored";
  setWarning(warning, os.str());
  state.time_offset_s = 0.0;
  restorePrior(state.timeOffsetIndex(), Eigen::VectorXd::Constant(1, opt.time_offset_std_s * opt.time_offset_std_s));
  ++time_offset_resets;
  return false;
}

std::string Estimator::Impl::implausibleIntrinsics() const {
  const CameraModel& c = state.camera;
  const CameraModel& c0 = opt.camera;
  std::ostringstream os;
  if (!c.parameters().allFinite()) return "not finite";
  for (int i = 0; i < 2; ++i) {
    const double rel = c.intrinsics()[i] / c0.intrinsics()[i] - 1.0;
    if (std::fabs(rel) > opt.max_focal_change)
      os << (i == 0 ? "fx" : "fy") << " " << 100.0 * rel << " % from the configured one (max_focal_change "
         << 100.0 * opt.max_focal_change << " %)";
  }
  if (!os.str().empty()) return os.str();
  if (std::fabs(c.cx() - 0.5 * c.width()) > 0.25 * c.width() || std::fabs(c.cy() - 0.5 * c.height()) > 0.25 * c.height()) {
    os << "principal point (" << c.cx() << ", " << c.cy() << ") px outside the central half of the image";
    return os.str();
  }
  if (!c.distortionMonotonicOverImage()) return "distortion folds back inside the image";
  return std::string();
}

bool Estimator::Impl::keepIntrinsicsPlausible(std::string* warning) {
  if (!state.estimate_intrinsics) return true;
  const std::string why = implausibleIntrinsics();
  if (why.empty()) return true;
  state.camera = opt.camera;
  restorePrior(state.intrinsicIndex(), intrinsicsPrior());
  ++intrinsics_resets;
  // Once per waiting_log_period_s: a calibration far off can trip this on every frame.
  if (state.imu.t_s - last_intrinsics_warn_t >= opt.waiting_log_period_s) {
    last_intrinsics_warn_t = state.imu.t_s;
    setWarning(warning, "camera intrinsics estimate implausible (" + why +
                            "): reset to the configured calibration, its prior restored (" +
                            std::to_string(intrinsics_resets) + " resets so far)");
  }
  return false;
}

void Estimator::Impl::drainPending(std::string* warning) {
  auto covered = [this](const FeatureFrame& f) { return !imu.empty() && imu.back().t_s >= imuTime(f); };
  pending.release(covered, [this, warning](FeatureFrame&& f, ImuWaitRelease why) {
    if (why != ImuWaitRelease::kCovered) {
      setWarning(warning, why == ImuWaitRelease::kOverflow
                              ? "a frame was dropped: the queue of frames waiting for their IMU is full"
                              : "a frame waited too long for its IMU and was dropped");
      return;
    }
    EstimatorOutput o;
    std::string w;
    processFrame(f, &o, &w);
    if (outputs.size() >= kMaxOutputs) outputs.pop_front();
    outputs.push_back(o);
  });
}

Estimator::Estimator(const EstimatorOptions& options) {
  const std::string err = options.validate();
  if (!err.empty()) throw std::invalid_argument("EstimatorOptions: " + err);
  impl_ = std::make_unique<Impl>(options);
}

Estimator::~Estimator() = default;

bool Estimator::addImu(const ImuSample& s, std::string* warning) {
  Impl& m = *impl_;
  const bool had = !m.imu.empty();
  const ImuSample prev = had ? m.imu.back() : ImuSample();
  const ImuPushResult r = m.imu.push(s);
  if (r != ImuPushResult::kAccepted) {
    setWarning(warning, toString(r));
    return false;
  }
  if (m.initialized && !m.diverged && had && prev.t_s >= m.fast.t_s) {
    m.propagator.propagate(prev, s, &m.fast, nullptr, nullptr);
  }
  if (!m.pending.empty()) m.drainPending(nullptr);
  return true;
}

bool Estimator::addFeatures(const FeatureFrame& frame, EstimatorOutput* out, std::string* warning) {
  Impl& m = *impl_;
  EstimatorOutput local;
  if (out == nullptr) out = &local;
  *out = EstimatorOutput();
  out->frame_t_s = frame.t_s;
  m.fillOutput(out);
  out->health = m.initialized ? (m.diverged ? Health::kDiverged : Health::kOk) : Health::kNotInitialized;
  if (!std::isfinite(frame.t_s)) {
    setWarning(warning, "frame with non-finite timestamp dropped");
    return false;
  }
  if (!(frame.t_s > m.last_frame_t)) {
    setWarning(warning, "frame timestamp not increasing (duplicate or out of order): frame dropped");
    return false;
  }
  if (!m.imu.empty() && m.imuTime(frame) < m.imu.front().t_s && m.initialized) {
    setWarning(warning, "frame older than the buffered IMU: frame dropped");
    return false;
  }
  if (m.initialized && !(m.imuTime(frame) > m.state.imu.t_s)) {
    setWarning(warning, "frame not newer than the filter state: frame dropped");
    return false;
  }
  m.last_frame_t = frame.t_s;
  // Frames wait for their IMU (core/imu/imu_wait_queue.h); ones that waited too long, measured on
  // newer frames, go.
  if (m.pending.empty() && !m.imu.empty() && m.imu.back().t_s >= m.imuTime(frame))
    return m.processFrame(frame, out, warning);
  m.pending.push(frame, frame.t_s);
  out->frame_processed = false;
  m.drainPending(warning);
  if (warning && warning->empty()) *warning = "frame queued until its IMU arrives";
  return true;
}

void Estimator::reset() { impl_->resetState(); }

bool Estimator::restartFrameTimeline() {
  Impl& m = *impl_;
  if (m.initialized) return false;
  m.pending.clear();
  m.init.reset();
  m.dynamic_window.clear();
  m.dynamic_window_s = m.dynamic.options().window_duration_s;
  m.last_dynamic_try_t = -1e300;
  m.dynamic_why.clear();
  m.last_wait_log_t = -1e300;
  m.features.clear();
  m.last_frame_t = -1e300;
  return true;
}

bool Estimator::initialized() const { return impl_->initialized; }

bool Estimator::latestImuState(ImuState* s) const {
  if (!impl_->initialized || impl_->diverged) return false;
  *s = impl_->fast;
  return true;
}

const EstimatorOptions& Estimator::options() const { return impl_->opt; }

bool Estimator::initialize(const ImuState& x, const Eigen::Matrix<double, 15, 15>& P_imu, std::string* warning) {
  if (!x.allFinite() || !P_imu.allFinite()) {
    setWarning(warning, "initial state or covariance not finite");
    return false;
  }
  const Mat15 Ps = 0.5 * (P_imu + P_imu.transpose());
  if (Ps.llt().info() != Eigen::Success) {
    setWarning(warning, "initial covariance not positive definite");
    return false;
  }
  ImuState s = x;
  s.q_w_b = s.q_w_b.normalized();
  impl_->features.clear();
  impl_->startFilter(s, Ps);
  impl_->last_frame_t = std::max(impl_->last_frame_t, -1e300);
  return true;
}

bool Estimator::popOutput(EstimatorOutput* out) {
  if (impl_->outputs.empty()) return false;
  *out = impl_->outputs.front();
  impl_->outputs.pop_front();
  return true;
}

const FilterState& Estimator::filterState() const { return impl_->state; }

}  // namespace mono_msckf
