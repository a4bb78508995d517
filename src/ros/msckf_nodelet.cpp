#include "mono_msckf/ros/msckf_nodelet.h"

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include <geometry_msgs/Vector3Stamped.h>
#include <pluginlib/class_list_macros.hpp>

#include "mono_msckf/core/filter/update.h"
#include "mono_msckf/ros/conversions.h"
#include "mono_msckf/ros/ros_param_source.h"

namespace mono_msckf {

MsckfNodelet::~MsckfNodelet() {
  // No new deliveries, then wait for the callbacks still running (callback_gate.h).
  diag_timer_.stop();
  imu_sub_.shutdown();
  features_sub_.shutdown();
  reset_srv_.shutdown();
  write_calibration_srv_.shutdown();
  gate_.close();
  // On shutdown (manager stopped, nodelet unloaded) the calibration the run ended with is kept.
  std::lock_guard<std::mutex> lock(mutex_);
  std::string summary;
  if (running_ && have_initialized_output_) {
    const bool ok = writeCalibrationLocked(&summary);
    std::fprintf(stderr, "[mono_msckf] %s calibration on shutdown: %s\n", ok ? "wrote the estimated" : "could not write the",
                 summary.c_str());
  }
}

void MsckfNodelet::onInit() {
  ros::NodeHandle& nh = getMTNodeHandle();
  ros::NodeHandle& pnh = getMTPrivateNodeHandle();
  // No callback runs before running_ is set (last line): onInit needs no lock, and must not hold
  // mutex_ while it creates ROS entities (their internal locks would then be ordered both ways
  // against mutex_ with the diagnostics timer; ThreadSanitizer reports it).

  std::string errors;
  if (!loadRosConfig(pnh, &config_, &ros_, &errors)) {
    std::istringstream lines(errors);
    for (std::string line; std::getline(lines, line);) NODELET_FATAL("%s", line.c_str());
    NODELET_FATAL("invalid configuration: MsckfNodelet does not run (fix the parameters above)");
    return;
  }
  try {
    estimator_ = makeEstimator(config_);
  } catch (const std::exception& e) {
    NODELET_FATAL("estimator options rejected: %s; MsckfNodelet does not run", e.what());
    return;
  }
  std::ostringstream os;
  config_.print(os);
  NODELET_INFO("configuration:\n%s", os.str().c_str());

  frame_time_.setTimeOptions(ros_.timeGuard());
  imu_.configure(static_cast<std::size_t>(ros_.imu_inbox_capacity), ros_.timeGuard(), config_.imu_rate_hz);
  // One gyro reading's variance: continuous density^2 times the sample rate.
  gyro_var_ = config_.estimator.propagator.noise.gyro_noise_density * config_.estimator.propagator.noise.gyro_noise_density *
              config_.imu_rate_hz;
  path_.header.frame_id = ros_.world_frame;

  odom_pub_ = nh.advertise<nav_msgs::Odometry>("odom", 50);
  if (ros_.publish_imu_rate_odom) odom_imu_pub_ = nh.advertise<nav_msgs::Odometry>("odom_imu_rate", 200);
  path_pub_ = nh.advertise<nav_msgs::Path>("path", 2);
  points_pub_ = nh.advertise<sensor_msgs::PointCloud2>("points", 10);
  gyro_bias_pub_ = nh.advertise<geometry_msgs::Vector3Stamped>("gyro_bias", 10);
  tf_.reset(new tf2_ros::TransformBroadcaster());
  reset_srv_ = pnh.advertiseService("reset", &MsckfNodelet::resetService, this);
  write_calibration_srv_ = pnh.advertiseService("write_calibration", &MsckfNodelet::writeCalibrationService, this);

  updater_.reset(new diagnostic_updater::Updater(nh, pnh, getName()));
  updater_->setHardwareID("mono_msckf");
  updater_->add("filter", this, &MsckfNodelet::produceDiagnostics);
  diag_timer_ = nh.createWallTimer(ros::WallDuration(ros_.diagnostics_period_s), &MsckfNodelet::diagnosticsTimer, this);

  // IMU never dropped by ROS: large queue, TCP no-delay (small messages, latency matters).
  imu_sub_ = nh.subscribe("imu", static_cast<uint32_t>(ros_.imu_queue_size), &MsckfNodelet::imuCallback, this,
                          ros::TransportHints().tcpNoDelay());
  features_sub_ = nh.subscribe("features", static_cast<uint32_t>(ros_.features_queue_size),
                               &MsckfNodelet::featuresCallback, this);
  running_ = true;
  NODELET_INFO("MsckfNodelet running: imu on %s, features on %s; publishing odom, path, points, tf %s -> %s -> %s; "
               "EKF kernels %s",
               imu_sub_.getTopic().c_str(), features_sub_.getTopic().c_str(), ros_.world_frame.c_str(),
               ros_.imu_frame.c_str(), ros_.camera_frame.c_str(), correctionKernelsInUse());
}

void MsckfNodelet::imuCallback(const sensor_msgs::ImuConstPtr& msg) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass || !running_) return;
  imu_.push(imuFromMsg(*msg));
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;  // a frame is being processed: it drains the inbox before releasing
  drainImuLocked();
}

void MsckfNodelet::drainImuLocked() {
  const std::size_t lost = imu_.drain([this](const ImuStreamCheck::Result& r) { handleImuLocked(r); });
  if (lost > 0)
    NODELET_ERROR_THROTTLE(1.0, "IMU inbox full (the filter stalled?): %zu oldest samples dropped, %zu in total", lost,
                           imu_.overflowTotal());
}

void MsckfNodelet::handleImuLocked(const ImuStreamCheck::Result& r) {
  if (!r.message.empty()) NODELET_WARN_THROTTLE(1.0, "%s", r.message.c_str());
  if (r.action == ImuStreamCheck::Action::kDrop) return;
  if (r.action == ImuStreamCheck::Action::kRestart) resetLocked(r.message);
  const ImuSample& s = r.sample;
  ++imu_count_;
  last_gyro_ = s.gyro_rad_s;
  std::string warning;
  if (!estimator_->addImu(s, &warning)) {
    imu_.countDropped();
    NODELET_WARN_THROTTLE(1.0, "IMU sample at %.6f refused: %s", s.t_s, warning.c_str());
  } else if (!warning.empty()) {
    NODELET_WARN_THROTTLE(1.0, "IMU: %s", warning.c_str());
  }
  drainOutputsLocked();
  if (ros_.publish_imu_rate_odom) publishImuRateOdomLocked();
}

void MsckfNodelet::featuresCallback(const ImageFeaturesConstPtr& msg) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass || !running_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    featuresLocked(msg);
  }
  // IMU that arrived while the frame was processed and found the mutex taken.
  while (imu_.waiting()) {
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) break;  // the holder drains it
    drainImuLocked();
  }
}

void MsckfNodelet::featuresLocked(const ImageFeaturesConstPtr& msg) {
  drainImuLocked();
  // The image stamp is camera time; the filter runs on IMU time.
  const double t = msg->header.stamp.toSec() + config_.timeshift_cam_imu_s;
  if (!(t > 0.0)) {
    ++frames_dropped_;
    NODELET_WARN_THROTTLE(1.0, "features stamp %.6f + timeshift_cam_imu %.6f s is not a positive time: dropped",
                          msg->header.stamp.toSec(), config_.timeshift_cam_imu_s);
    return;
  }
  released_frames_.clear();
  frame_time_.push(msg, t, imu_.check().restarts(), config_.camera.rate_hz, &released_frames_);
  using A = FrameStampCheck<ImageFeaturesConstPtr>::Action;
  for (const auto& r : released_frames_) {
    switch (r.action) {
      case A::kRestart:
        resetLocked("features " + r.message);
        break;
      case A::kAfterImuRestart:
        // The IMU stream showed the jump first and reset the filter (the features lag behind it by
        // the front-end's latency, seconds of data at 5x play). Frames of the old timeline that
        // arrived after that reset are forgotten (queued for IMU that will never come, they would
        // make the new frames look out of order).
        if (!estimator_->restartFrameTimeline())
          resetLocked("features " + r.message + " (filter initialized on stale frames)");
        else
          NODELET_WARN("features %s: frames of the old timeline forgotten", r.message.c_str());
        break;
      case A::kDrop:
        ++frames_dropped_;
        NODELET_WARN_THROTTLE(1.0, "features %s", r.message.c_str());
        continue;
      case A::kUse:
        // A jump ahead: frames missing for a while (camera outage, frames dropped upstream under
        // load) while the IMU went on; the filter propagates across, nothing to reset.
        if (!r.message.empty()) NODELET_WARN("features %s", r.message.c_str());
        if (r.missing > 0)
          NODELET_WARN("%d frame(s) missing before %.3f (gap %.3f s): dropped upstream (queue full or camera)",
                       r.missing, r.t_s, r.gap_s);
        break;
    }
    processFeaturesLocked(r.item, r.t_s);
  }
  drainImuLocked();  // samples that arrived while this frame was processed
}

void MsckfNodelet::processFeaturesLocked(const ImageFeaturesConstPtr& msg, double t_s) {
  FeatureFrame frame;
  std::string why;
  if (!featuresFromMsg(*msg, &frame, &why)) {
    ++frames_dropped_;
    NODELET_WARN_THROTTLE(1.0, "malformed features message at %.6f: %s; dropped", msg->header.stamp.toSec(), why.c_str());
    return;
  }
  frame.t_s = t_s;
  ++frames_in_;
  EstimatorOutput out;
  std::string warning;
  if (!estimator_->addFeatures(frame, &out, &warning)) {
    ++frames_dropped_;
    if (out.health == Health::kDiverged) {
      // The facade refuses frames once diverged until reset(): reset here, never stall.
      NODELET_ERROR("filter diverged (%s): resetting, re-initializing (still scene or motion)", out.health_message.c_str());
      noteDivergenceLocked(out);
      resetLocked("divergence");
    } else {
      NODELET_WARN_THROTTLE(1.0, "frame at %.6f dropped by the filter: %s", frame.t_s, warning.c_str());
    }
  } else {
    if (!warning.empty()) NODELET_WARN_THROTTLE(1.0, "filter: %s", warning.c_str());
    if (out.frame_processed) publishOutputLocked(out);
  }
  if (!warning.empty()) last_warning_ = warning;
  drainOutputsLocked();
}

void MsckfNodelet::drainOutputsLocked() {
  EstimatorOutput out;
  while (estimator_->popOutput(&out)) publishOutputLocked(out);
}

void MsckfNodelet::publishOutputLocked(const EstimatorOutput& out) {
  ++frames_out_;
  if (out.health == Health::kDegraded) ++frames_degraded_;
  last_output_ = out;
  have_output_ = true;
  if (out.just_initialized) NODELET_INFO("filter initialized at t = %.3f s", out.state.t_s);
  if (out.health == Health::kDiverged) {
    NODELET_ERROR("filter diverged at t = %.3f s (%s): resetting, re-initializing (still scene or motion)", out.state.t_s,
                  out.health_message.c_str());
    noteDivergenceLocked(out);
    resetLocked("divergence");
    return;
  }
  if (!out.initialized) return;
  last_initialized_output_ = out;
  have_initialized_output_ = true;
  const ImuState& s = out.state;
  nav_msgs::OdometryPtr odom(new nav_msgs::Odometry);
  stateToOdometry(s, out.P_imu, last_gyro_, gyro_var_, ros_.world_frame, ros_.imu_frame, odom.get());
  odom_pub_.publish(odom);
  // The front-end seeds KLT and steers the ORB pattern with the gyro: without the bias (EuRoC's z
  // axis: ~0.08 rad/s, 0.2 deg per frame) the prediction is off by it.
  geometry_msgs::Vector3StampedPtr bias(new geometry_msgs::Vector3Stamped);
  bias->header.stamp = ros::Time(out.frame_t_s);  // the frame's time as the front-end knows it
  bias->header.frame_id = ros_.imu_frame;
  bias->vector.x = s.bg_rad_s.x();
  bias->vector.y = s.bg_rad_s.y();
  bias->vector.z = s.bg_rad_s.z();
  gyro_bias_pub_.publish(bias);

  geometry_msgs::PoseStamped pose;
  pose.header = odom->header;
  pose.pose = odom->pose.pose;
  path_.header.stamp = odom->header.stamp;
  path_.poses.push_back(pose);
  if (path_.poses.size() > static_cast<std::size_t>(ros_.max_path_length))
    path_.poses.erase(path_.poses.begin(), path_.poses.begin() + (path_.poses.size() - ros_.max_path_length));
  if (path_pub_.getNumSubscribers() > 0) path_pub_.publish(path_);

  if (points_pub_.getNumSubscribers() > 0) {
    sensor_msgs::PointCloud2Ptr cloud(new sensor_msgs::PointCloud2);
    pointsToCloud(out.points_in_w, s.t_s, ros_.world_frame, cloud.get());
    points_pub_.publish(cloud);
  }
  if (ros_.publish_tf) {
    std::vector<geometry_msgs::TransformStamped> tfs;
    tfs.push_back(poseToTransform(s.q_w_b, s.p_b_in_w, s.t_s, ros_.world_frame, ros_.imu_frame));
    tfs.push_back(poseToTransform(out.extrinsics.q_b_c, out.extrinsics.p_c_in_b, s.t_s, ros_.imu_frame,
                                  ros_.camera_frame));
    tf_->sendTransform(tfs);
  }
}

void MsckfNodelet::publishImuRateOdomLocked() {
  ImuState s;
  if (!have_output_ || !estimator_->latestImuState(&s)) return;
  nav_msgs::OdometryPtr odom(new nav_msgs::Odometry);
  // Covariance of the last frame update: the propagated one is not exposed by the facade.
  stateToOdometry(s, last_output_.P_imu, last_gyro_, gyro_var_, ros_.world_frame, ros_.imu_frame, odom.get());
  odom_imu_pub_.publish(odom);
}

// The stream checks are not reset: they follow the stamps themselves (a jump of the timeline is
// detected and confirmed there), and a reset must not make a wild stamp look like the new timeline.
void MsckfNodelet::resetLocked(const std::string& why) {
  ++resets_;
  NODELET_WARN("resetting the filter: %s", why.c_str());
  estimator_->reset();
  path_.poses.clear();
  have_output_ = false;
}

// A divergence resets the filter at once, but /diagnostics must still show it: it stays ERROR until
// the filter initializes again, and at least diverged_report_s of wall time.
void MsckfNodelet::noteDivergenceLocked(const EstimatorOutput& out) {
  ++divergences_;
  divergence_message_ = "diverged at t = " + std::to_string(out.state.t_s) + " s: " + out.health_message +
                        "; filter reset, re-initializing";
  divergence_wall_ = ros::WallTime::now();
}

bool MsckfNodelet::resetService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass) return false;  // shutting down
  std::lock_guard<std::mutex> lock(mutex_);
  if (!running_) {
    res.success = false;
    res.message = "not running (invalid configuration)";
    return true;
  }
  resetLocked("reset service called");
  res.success = true;
  res.message = "filter reset; re-initializing (still scene or motion, estimator/init_mode)";
  return true;
}

bool MsckfNodelet::writeCalibrationLocked(std::string* summary) {
  if (!have_initialized_output_) {
    *summary = "the filter has not initialized yet: nothing estimated";
    return false;
  }
  std::string dir = ros_.calibration_dir;
  if (dir.empty()) {
    const char* ros_home = std::getenv("ROS_HOME");
    const char* home = std::getenv("HOME");
    dir = ros_home ? ros_home : std::string(home ? home : ".") + "/.ros";
  }
  std::string error;
  const std::string provenance = "MsckfNodelet " + getName() + ", " + std::to_string(frames_out_) + " frames";
  if (!writeEstimatedCalibration(dir, config_, last_initialized_output_, provenance, summary, &error)) {
    *summary = error;
    return false;
  }
  return true;
}

bool MsckfNodelet::writeCalibrationService(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass) return false;  // shutting down
  std::lock_guard<std::mutex> lock(mutex_);
  std::string summary;
  res.success = running_ && writeCalibrationLocked(&summary);
  res.message = running_ ? summary : "not running (invalid configuration)";
  if (res.success) NODELET_INFO("wrote the estimated calibration: %s", summary.c_str());
  return true;
}

void MsckfNodelet::diagnosticsTimer(const ros::WallTimerEvent&) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass) return;
  if (updater_) updater_->force_update();
}

void MsckfNodelet::produceDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat) {
  std::lock_guard<std::mutex> lock(mutex_);
  const bool init = estimator_ && estimator_->initialized();
  if (!running_) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::ERROR, "invalid configuration: not running");
  } else if (!divergence_message_.empty() &&
             (!init || (ros::WallTime::now() - divergence_wall_).toSec() < kDivergenceReportS)) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::ERROR, divergence_message_);
  } else if (init && have_output_ && last_output_.health == Health::kDegraded) {
    // A divergence symptom (gate rejections, NIS, covariance growth): still running, ERROR + reset follow
    // if it lasts estimator/health_diverged_after_s.
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN, "degraded: " + last_output_.health_message);
  } else if (!init) {
    stat.summary(diagnostic_msgs::DiagnosticStatus::WARN,
                 "not initialized: " + (have_output_ ? last_output_.health_message : std::string("no frame yet")));
  } else {
    stat.summary(diagnostic_msgs::DiagnosticStatus::OK, "tracking");
  }
  stat.add("initialized", init);
  stat.add("features used (last frame)", have_output_ ? last_output_.features_used : 0);
  stat.add("update time ms (last frame)", have_output_ ? last_output_.timings.total_ms : 0.0);
  stat.add("clones", have_output_ ? last_output_.clones : 0);
  stat.add("SLAM features", have_output_ ? last_output_.slam_features : 0);
  stat.add("health", have_output_ ? last_output_.health_message : std::string("no frame yet"));
  stat.add("imu samples", imu_count_);
  stat.add("imu dropped", imu_.check().dropped());
  stat.add("imu missing (gaps)", imu_.check().missing());
  stat.add("frames in", frames_in_);
  stat.add("frames out", frames_out_);
  stat.add("frames dropped", frames_dropped_);
  stat.add("frames missing upstream", frame_time_.missing());
  stat.add("resets", resets_);
  stat.add("divergences", divergences_);
  stat.add("imu wild stamps dropped", imu_.check().wild());
  stat.add("imu timeline restarts", imu_.check().restarts());
  stat.add("imu inbox overflow", imu_.overflowTotal());
  stat.add("frames degraded", frames_degraded_);
  if (have_output_ && last_output_.health_stats.gate_judged) {
    stat.add("gate reject fraction (window)", last_output_.health_stats.gate_reject_fraction);
    stat.add("NIS per dof (window)", last_output_.health_stats.nis_per_dof);
  }
  stat.add("position std m", have_output_ ? last_output_.health_stats.pos_std_m : 0.0);
  stat.add("image noise px (in use)",
           have_output_ ? last_output_.pixel_noise_px : config_.estimator.pixel_noise_std_px);
  const ImuNoise& imu_noise = have_output_ ? last_output_.imu_noise : config_.estimator.propagator.noise;
  stat.add("gyro noise density (in use)", imu_noise.gyro_noise_density);
  stat.add("accel noise density (in use)", imu_noise.accel_noise_density);
  // The camera-IMU time offset in force: configured timeshift + online estimate (t_imu = t_cam + shift).
  stat.add("timeshift_cam_imu ms (config + estimate)",
           1e3 * (config_.timeshift_cam_imu_s + (have_output_ ? last_output_.time_offset_s : 0.0)));
  stat.add("time offset estimate std ms", have_output_ ? 1e3 * last_output_.time_offset_std_s : 0.0);
  stat.add("time offset resets", have_output_ ? last_output_.time_offset_resets : 0);
  if (config_.estimator.intrinsicsEstimated()) {
    const Eigen::Matrix<double, 8, 1> k =
        have_output_ ? last_output_.camera_parameters : config_.estimator.camera.parameters();
    stat.add("intrinsics fx fy cx cy px", std::to_string(k[0]) + " " + std::to_string(k[1]) + " " +
                                              std::to_string(k[2]) + " " + std::to_string(k[3]));
    stat.add("intrinsics resets", have_output_ ? last_output_.intrinsics_resets : 0);
  }
  stat.add("last warning", last_warning_);
}

}  // namespace mono_msckf

PLUGINLIB_EXPORT_CLASS(mono_msckf::MsckfNodelet, nodelet::Nodelet)
