#include "mono_msckf/core/frontend/frontend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "mono_msckf/core/imu/propagator.h"

namespace mono_msckf {

namespace {

class StopWatch {
 public:
  StopWatch() : t0_(std::chrono::steady_clock::now()) {}
  double ms() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
  }

 private:
  std::chrono::steady_clock::time_point t0_;
};

void appendWarning(std::string* warning, const std::string& msg) {
  if (!warning) return;
  if (!warning->empty()) *warning += "; ";
  *warning += msg;
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

}  // namespace

const OptionList<FrontendOptions>& frontendOptionList() {
  using O = FrontendOptions;
  using Eq = FrontendOptions::Equalization;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.nest("detector/", &O::detector, detectorOptionList())
        .nest("klt/", &O::klt, kltOptionList())
        .nest("anchor/", &O::anchor, anchorOptionList())
        .nest("ransac/", &O::ransac, ransacOptionList())
        .nest("orb_gate/", &O::orb_gate, orbGateOptionList())
        .addEnum<Eq>("equalization", &O::equalization,
                     {{"none", Eq::kNone}, {"histogram", Eq::kHistogram}, {"clahe", Eq::kClahe}},
                     "image equalization before tracking")
        .add("clahe_clip_limit", &O::clahe_clip_limit, checks::positive<double>(), "",
             "CLAHE contrast limit (only with equalization: clahe)")
        .add("use_gyro_prediction", &O::use_gyro_prediction, checks::any<bool>(), "",
             "seed KLT with the gyro-predicted feature position")
        .add("seed_with_last_flow", &O::seed_with_last_flow, checks::any<bool>(), "",
             "add to the KLT seed the track's last image motion that the gyro rotation did not explain (faster KLT, "
             "slightly less accurate: docs/ros.md, Offline speed)")
        .add("max_rotation_rad", &O::max_rotation_rad, checks::interval(0.0, true, M_PI, false), "rad",
             "a larger rotation between two frames resets the tracks (the views barely overlap)")
        .add("max_frame_gap_s", &O::max_frame_gap_s, checks::positive<double>(), "s",
             "a longer gap between two frames resets the tracks")
        .add("max_gyro_extrapolation_s", &O::max_gyro_extrapolation_s, checks::atLeast(0.0), "s",
             "the gyro may lag the image by this much (the last reading is held)")
        .add("min_mean_intensity", &O::min_mean_intensity, checks::within(0.0, 255.0), "gray",
             "a darker image (mean gray) gives no features")
        .add("max_mean_intensity", &O::max_mean_intensity, checks::within(0.0, 255.0), "gray",
             "a brighter image gives no features")
        .add("min_std_intensity", &O::min_std_intensity, checks::atLeast(0.0), "gray",
             "a flatter image (gray std) gives no features")
        .rule("min_mean_intensity < max_mean_intensity", [](const O& o) {
          return o.min_mean_intensity < o.max_mean_intensity ? std::string()
                                                             : "min_mean_intensity must be < max_mean_intensity";
        });
    return l;
  }();
  return list;
}

std::string FrontendOptions::validate() const { return frontendOptionList().errorText(*this); }

void FrontendOptions::print(std::ostream& os) const {
  os << "FrontendOptions:\n";
  frontendOptionList().print(os, *this);
}

Frontend::Frontend(const CameraModel& camera, const Extrinsics& camera_to_body, const FrontendOptions& options)
    : camera_(camera),
      extrinsics_(camera_to_body),
      R_b_c_(camera_to_body.q_b_c.toRotationMatrix()),
      options_(options),
      detector_(options.detector),
      tracker_(options.klt),
      refiner_(options.anchor),
      orb_(options.orb_gate.box_px, options.orb_gate.orientation == OrbOrientation::kIntensityCentroid),
      imu_(4000) {}

void Frontend::addImu(const ImuSample& sample) {
  if (imu_.push(sample) != ImuPushResult::kAccepted) ++imu_rejected_;
}

void Frontend::reset() {
  tracks_.clear();
}

bool Frontend::gyroRotation(double t0_s, double t1_s, Mat3* R_cprev_ccur) const {
  if (imu_.empty() || !(t1_s > t0_s) || imu_.front().t_s > t0_s) return false;
  const double t_end = std::min(t1_s, imu_.back().t_s);
  if (t1_s - t_end > options_.max_gyro_extrapolation_s || t_end < t0_s) return false;
  Quaternion q_b0_b1;
  if (t_end > t0_s) {
    std::vector<ImuSample> s;
    if (!imu_.between(t0_s, t_end, &s)) return false;
    for (std::size_t k = 0; k + 1 < s.size(); ++k) {
      const double dt = s[k + 1].t_s - s[k].t_s;
      if (!(dt > 0.0)) continue;
      q_b0_b1 = q_b0_b1 * Quaternion::exp(twoSampleAxisAngle(s[k].gyro_rad_s - gyro_bias_,
                                                             s[k + 1].gyro_rad_s - gyro_bias_, dt));
    }
  }
  if (t1_s > t_end)  // the gyro lags the image a little: hold its last reading
    q_b0_b1 = q_b0_b1 * Quaternion::exp((imu_.back().gyro_rad_s - gyro_bias_) * (t1_s - t_end));
  const Mat3 R_b0_b1 = q_b0_b1.normalized().toRotationMatrix();
  *R_cprev_ccur = R_b_c_.transpose() * R_b0_b1 * R_b_c_;
  return true;
}

bool Frontend::checkTime(double t_s, std::string* warning) const {
  if (!std::isfinite(t_s)) {
    appendWarning(warning, "image time is not finite: frame dropped");
    return false;
  }
  if (has_prev_ && !(t_s > prev_t_s_)) {
    appendWarning(warning, "image at t=" + fmt(t_s, 15) + " s is not newer than the last one (" + fmt(prev_t_s_, 15) +
                               " s): frame dropped");
    return false;
  }
  return true;
}

void Frontend::prepare(const cv::Mat& image, PreparedImage* out) const {
  const StopWatch total;
  // Everything reset but the pyramid and ORB buffers, which are rebuilt in place (used only when usable).
  out->accepted = out->usable = false;
  out->warning.clear();
  out->gray.release();  // may share the pixels of an older frame still held elsewhere
  out->mean = out->stddev = 0.0;
  out->pyramid_ms = out->orb_ms = out->total_ms = 0.0;
  std::string* warning = &out->warning;
  if (image.empty()) {
    appendWarning(warning, "empty image: frame dropped");
    return;
  }
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    appendWarning(warning, "unsupported image type " + std::to_string(image.type()) +
                               " (need 8-bit mono, BGR or BGRA): frame dropped");
    return;
  }
  if (image.cols != camera_.width() || image.rows != camera_.height()) {
    appendWarning(warning, "image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                               ", calibration is " + std::to_string(camera_.width()) + "x" +
                               std::to_string(camera_.height()) + ": frame dropped");
    return;
  }
  out->accepted = true;
  cv::Mat gray;
  if (image.channels() == 1) {
    gray = image;
  } else {
    cv::cvtColor(image, gray, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    appendWarning(warning, "colour image converted to gray");
  }

  // Black, saturated or featureless (lens cap, auto-exposure jump): nothing can be tracked into it.
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  out->mean = mean[0];
  out->stddev = stddev[0];
  out->usable = !(out->mean < options_.min_mean_intensity || out->mean > options_.max_mean_intensity ||
                  out->stddev < options_.min_std_intensity);
  if (!out->usable) {
    out->gray = gray;
    out->total_ms = total.ms();
    return;
  }

  if (options_.equalization == FrontendOptions::Equalization::kHistogram) {
    cv::equalizeHist(gray, out->gray);
  } else if (options_.equalization == FrontendOptions::Equalization::kClahe) {
    cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(options_.clahe_clip_limit, cv::Size(8, 8));
    clahe->apply(gray, out->gray);
  } else {
    out->gray = gray;
  }
  {
    const StopWatch sw;
    tracker_.buildPyramid(out->gray, &out->pyramid);
    out->pyramid_ms = sw.ms();
  }
  if (options_.orb_gate.enabled) {
    const StopWatch sw;
    orb_.prepareImage(out->gray, &out->orb);
    out->orb_ms = sw.ms();
  }
  out->total_ms = total.ms();
}

bool Frontend::process(const cv::Mat& image, double t_s, FeatureFrame* out, std::string* warning) {
  prepare(image, &spare_);
  return process(std::move(spare_), t_s, out, warning);
}

bool Frontend::process(PreparedImage&& image, double t_s, FeatureFrame* out, std::string* warning) {
  const StopWatch total;
  if (warning) warning->clear();
  if (!checkTime(t_s, warning)) return false;
  if (!image.warning.empty()) appendWarning(warning, image.warning);
  if (!image.accepted) return false;

  FeatureFrame frame;
  frame.t_s = t_s;
  debug_.tracks.clear();
  debug_.t_s = t_s;
  debug_.ransac = RansacResult();

  if (!image.usable) {
    appendWarning(warning, "image unusable (mean " + fmt(image.mean) + ", std " + fmt(image.stddev) + "): " +
                               std::to_string(tracks_.size()) + " tracks reset");
    tracks_.clear();
    has_prev_ = true;
    prev_t_s_ = t_s;
    imu_.dropBefore(t_s);
    frame.timings.total_ms = total.ms() + image.total_ms;
    *out = frame;
    return true;
  }

  // Swaps, not moves: the caller's PreparedImage gets the buffers of the frame before the last back.
  gray_ = image.gray;
  std::swap(cur_pyramid_, image.pyramid);
  frame.timings.track_ms += image.pyramid_ms;
  if (options_.orb_gate.enabled) {
    orb_.use(&image.orb);
    frame.timings.orb_gate_ms += image.orb_ms;
  }

  if (has_prev_ && !tracks_.empty()) {
    if (t_s - prev_t_s_ > options_.max_frame_gap_s) {
      appendWarning(warning, "gap of " + fmt(t_s - prev_t_s_) + " s since the last image: " +
                                 std::to_string(tracks_.size()) + " tracks reset");
      tracks_.clear();
    } else {
      trackFromPrevious(t_s, warning, &frame);
    }
  }
  addNewFeatures(&frame);
  fillOutput(t_s, &frame);

  std::swap(prev_pyramid_, cur_pyramid_);
  has_prev_ = true;
  prev_t_s_ = t_s;
  imu_.dropBefore(t_s);
  frame.timings.total_ms = total.ms() + image.total_ms;
  *out = frame;
  return true;
}

void Frontend::trackFromPrevious(double t_s, std::string* warning, FeatureFrame* out) {
  StopWatch sw;
  Mat3 R_cprev_ccur = Mat3::Identity();
  bool have_rotation = false;
  if (options_.use_gyro_prediction) {
    have_rotation = gyroRotation(prev_t_s_, t_s, &R_cprev_ccur);
    if (!have_rotation && (!imu_.empty() || imu_rejected_ > 0))
      appendWarning(warning, "gyro does not cover [" + fmt(prev_t_s_, 15) + ", " + fmt(t_s, 15) +
                                 "] s: KLT seeded without rotation, RANSAC without rotation");
  }
  if (have_rotation) {
    const double angle = logSO3(R_cprev_ccur).norm();
    if (angle > options_.max_rotation_rad) {
      appendWarning(warning, "gyro rotation of " + fmt(angle * 180.0 / M_PI) + " deg since the last image exceeds " +
                                 fmt(options_.max_rotation_rad * 180.0 / M_PI) + " deg: " +
                                 std::to_string(tracks_.size()) + " tracks reset");
      tracks_.clear();
      return;
    }
  }

  const std::size_t n = tracks_.size();
  std::vector<cv::Point2f> prev_px(n), rotated, seed, cur_px;
  for (std::size_t i = 0; i < n; ++i) prev_px[i] = tracks_[i].px;
  if (have_rotation)
    predictWithRotation(camera_, R_cprev_ccur, prev_px, &rotated);
  else
    rotated = prev_px;
  seed = rotated;
  // Trusted seeds (KltTracker's fine_first): a rotation from the gyro and a flow measured at the
  // last frame. A new track's seed is the rotation alone.
  std::vector<unsigned char> trusted(n, 0);
  if (options_.seed_with_last_flow) {
    const float xmax = static_cast<float>(gray_.cols - 1), ymax = static_cast<float>(gray_.rows - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const cv::Point2f s = rotated[i] + tracks_[i].unexplained_flow;
      if (!(s.x >= 0.0f && s.y >= 0.0f && s.x <= xmax && s.y <= ymax)) continue;
      seed[i] = s;
      trusted[i] = have_rotation && tracks_[i].length >= 2;
    }
  }
  std::vector<unsigned char> ok;
  tracker_.track(prev_pyramid_, cur_pyramid_, gray_.size(), prev_px, &seed, &cur_px, &ok, &trusted);
  if (options_.anchor.enabled) {
    // The pyramid's full-resolution level holds gray_'s pixels inside a border, which lets the
    // refiner's AVX2 gather read past a window's last pixel.
    const cv::Mat& full = cur_pyramid_.empty() ? gray_ : cur_pyramid_[0];
    for (std::size_t i = 0; i < n; ++i) {
      if (!ok[i]) continue;
      const AnchorRefiner::Result r = refiner_.refine(full, cur_px[i], &tracks_[i].anchor, &cur_px[i]);
      tracks_[i].reanchor = r != AnchorRefiner::Result::kRefined;
    }
  }

  // Survivors of KLT with a valid undistortion.
  std::vector<std::size_t> alive;
  std::vector<Eigen::Vector2d> x_prev, x_cur;
  alive.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector2d uv;
    if (ok[i] && camera_.undistort(Eigen::Vector2d(cur_px[i].x, cur_px[i].y), &uv)) {
      alive.push_back(i);
      x_prev.push_back(tracks_[i].uv_norm);
      x_cur.push_back(uv);
    } else {
      DebugTrack d;
      d.id = tracks_[i].id;
      d.prev_px = prev_px[i];
      d.cur_px = ok[i] ? cur_px[i] : prev_px[i];
      d.status = DebugTrack::Status::kLostKlt;
      debug_.tracks.push_back(d);
    }
  }
  out->timings.track_ms += sw.ms();

  sw = StopWatch();
  std::vector<unsigned char> inlier;
  debug_.ransac = rejectOutliers(x_prev, x_cur, R_cprev_ccur, 0.5 * (camera_.fx() + camera_.fy()), options_.ransac, &inlier);
  out->timings.ransac_ms += sw.ms();

  sw = StopWatch();
  // In-image roll from the previous to the current frame: the camera turning by +phi_z about its
  // optical axis turns the image content by -phi_z.
  const double roll_rad = have_rotation ? logSO3(R_cprev_ccur).z() : 0.0;
  const bool gyro_steer = options_.orb_gate.orientation == OrbOrientation::kGyro;
  std::vector<Track> kept;
  kept.reserve(alive.size());
  double max_disp = -1.0;
  for (std::size_t k = 0; k < alive.size(); ++k) {
    Track t = std::move(tracks_[alive[k]]);
    DebugTrack d;
    d.id = t.id;
    d.prev_px = t.px;
    d.cur_px = cur_px[alive[k]];
    if (!inlier[k]) {
      d.status = DebugTrack::Status::kRansacOutlier;
      debug_.tracks.push_back(d);
      continue;
    }
    GateResult gate = GateResult::kInlier;
    if (options_.orb_gate.enabled) {
      OrbDescriptor desc;
      const double angle = t.orb_angle_rad - roll_rad;
      const bool computed = gyro_steer ? orb_.computeAt(d.cur_px, angle, &desc) : orb_.compute(d.cur_px, &desc);
      if (t.has_descriptor && computed) {
        d.orb_distance = hammingDistance(t.descriptor, desc);
        const GateDecision g = classifyOrbDistance(d.orb_distance, options_.orb_gate);
        if (g == GateDecision::kOutlier) {
          d.status = DebugTrack::Status::kGateOutlier;
          debug_.tracks.push_back(d);
          continue;
        }
        gate = g == GateDecision::kInlier ? GateResult::kInlier : GateResult::kAmbiguousInlier;
        t.descriptor = desc;  // the next frame compares against this one (adjacent pairs, as the paper)
        t.orb_angle_rad = angle;
      } else {
        t.has_descriptor = computed;
        t.descriptor = desc;
        t.orb_angle_rad = angle;
      }
    }
    d.status = gate == GateResult::kInlier ? DebugTrack::Status::kInlier : DebugTrack::Status::kAmbiguousInlier;
    debug_.tracks.push_back(d);
    max_disp = std::max(max_disp, static_cast<double>(std::hypot(d.cur_px.x - t.px.x, d.cur_px.y - t.px.y)));
    t.unexplained_flow = d.cur_px - rotated[alive[k]];
    t.px = d.cur_px;
    t.uv_norm = x_cur[k];
    ++t.length;
    t.gate = gate;
    if (options_.anchor.enabled && t.reanchor) refiner_.anchor(gray_, t.px, &t.anchor);
    t.reanchor = false;
    kept.push_back(std::move(t));
  }
  tracks_.swap(kept);
  out->num_tracked = static_cast<int>(tracks_.size());
  out->max_displacement_px = tracks_.empty() ? -1.0 : max_disp;
  out->timings.orb_gate_ms += sw.ms();
}

void Frontend::addNewFeatures(FeatureFrame* out) {
  StopWatch sw;
  std::vector<cv::Point2f> live;
  live.reserve(tracks_.size());
  for (const auto& t : tracks_) live.push_back(t.px);
  if (!detector_.needsDetection(live, gray_.size())) {
    out->timings.detect_ms += sw.ms();
    return;
  }
  std::vector<cv::Point2f> added;
  // Level 1 of the KLT pyramid is the half-resolution image.
  const cv::Mat* half = KltTracker::pyramidLevel(cur_pyramid_, 1);
  detector_.detect(gray_, live, &added, half);
  std::vector<Track> fresh;
  fresh.reserve(added.size());
  for (const auto& p : added) {
    Track t;
    if (!camera_.undistort(Eigen::Vector2d(p.x, p.y), &t.uv_norm)) continue;
    t.px = p;
    fresh.push_back(t);
  }
  out->timings.detect_ms += sw.ms();

  sw = StopWatch();
  for (auto& t : fresh) {
    if (options_.orb_gate.enabled) t.has_descriptor = orb_.compute(t.px, &t.descriptor);
    if (options_.anchor.enabled) refiner_.anchor(gray_, t.px, &t.anchor);
    t.id = next_id_++;
    DebugTrack d;
    d.id = t.id;
    d.prev_px = d.cur_px = t.px;
    d.status = DebugTrack::Status::kNew;
    debug_.tracks.push_back(d);
    tracks_.push_back(std::move(t));
  }
  out->timings.orb_gate_ms += sw.ms();
}

void Frontend::fillOutput(double t_s, FeatureFrame* out) const {
  out->t_s = t_s;
  out->features.clear();
  out->features.reserve(tracks_.size());
  for (const auto& t : tracks_) {
    FeatureObservation o;
    o.id = t.id;
    o.uv_norm = t.uv_norm;
    o.px = Eigen::Vector2f(t.px.x, t.px.y);
    o.track_length = t.length;
    o.gate = t.gate;
    out->features.push_back(o);
  }
}

cv::Mat drawFrontendDebug(const cv::Mat& image, const FrontendDebug& debug) {
  cv::Mat bgr;
  if (image.empty()) return bgr;
  if (image.channels() == 1)
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  else if (image.channels() == 4)
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  else
    bgr = image.clone();
  for (const auto& t : debug.tracks) {
    cv::Scalar colour;
    switch (t.status) {
      case DebugTrack::Status::kNew: colour = cv::Scalar(255, 128, 0); break;
      case DebugTrack::Status::kInlier: colour = cv::Scalar(0, 220, 0); break;
      case DebugTrack::Status::kAmbiguousInlier: colour = cv::Scalar(0, 220, 220); break;
      case DebugTrack::Status::kLostKlt: colour = cv::Scalar(150, 150, 150); break;
      case DebugTrack::Status::kRansacOutlier: colour = cv::Scalar(255, 0, 255); break;
      case DebugTrack::Status::kGateOutlier: colour = cv::Scalar(0, 0, 255); break;
    }
    if (t.status != DebugTrack::Status::kNew) cv::line(bgr, t.prev_px, t.cur_px, colour, 1, cv::LINE_AA);
    if (t.status == DebugTrack::Status::kLostKlt || t.status == DebugTrack::Status::kRansacOutlier ||
        t.status == DebugTrack::Status::kGateOutlier) {
      cv::drawMarker(bgr, t.cur_px, colour, cv::MARKER_TILTED_CROSS, 7, 1);
    } else {
      cv::circle(bgr, t.cur_px, 3, colour, -1, cv::LINE_AA);
    }
  }
  return bgr;
}

}  // namespace mono_msckf
