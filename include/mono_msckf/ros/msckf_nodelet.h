// MsckfNodelet: the back-end adapter. IMU + ImageFeatures in; odom, path, points, tf, diagnostics out.
//
// Threading: subscriptions use the nodelet's multi-threaded handles; ONE mutex (mutex_) guards the
// Estimator and all adapter state below. Features, reset-service and diagnostics callbacks hold it
// for their whole body; IMU callbacks hand their sample over through the ImuIntake and take mutex_
// only if it is free (imu_intake.h), so an IMU callback never blocks a manager thread behind a
// filter update. The Estimator itself is never touched without mutex_.
#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include <diagnostic_updater/diagnostic_updater.h>
#include <nav_msgs/Path.h>
#include <nodelet/nodelet.h>
#include <ros/ros.h>
#include <sensor_msgs/Imu.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>

#include "mono_msckf/ImageFeatures.h"
#include "mono_msckf/core/config/pipeline_config.h"
#include "mono_msckf/core/estimator.h"
#include "mono_msckf/ros/adapter_options.h"
#include "mono_msckf/ros/callback_gate.h"
#include "mono_msckf/ros/imu_intake.h"
#include "mono_msckf/ros/frame_stamp_check.h"

namespace mono_msckf {

class MsckfNodelet : public nodelet::Nodelet {
 public:
  MsckfNodelet() = default;
  ~MsckfNodelet() override;

 private:
  void onInit() override;
  void imuCallback(const sensor_msgs::ImuConstPtr& msg);
  void featuresCallback(const ImageFeaturesConstPtr& msg);
  bool resetService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  bool writeCalibrationService(std_srvs::Trigger::Request& req, std_srvs::Trigger::Response& res);
  // Writes the calibration of the last initialized output (false, with why, when there is none).
  bool writeCalibrationLocked(std::string* summary);
  void diagnosticsTimer(const ros::WallTimerEvent&);
  void produceDiagnostics(diagnostic_updater::DiagnosticStatusWrapper& stat);

  // Everything below runs with mutex_ held.
  void featuresLocked(const ImageFeaturesConstPtr& msg);
  void processFeaturesLocked(const ImageFeaturesConstPtr& msg, double t_s);
  void drainImuLocked();
  void handleImuLocked(const ImuStreamCheck::Result& r);
  void resetLocked(const std::string& why);
  void noteDivergenceLocked(const EstimatorOutput& out);
  void drainOutputsLocked();
  void publishOutputLocked(const EstimatorOutput& out);
  void publishImuRateOdomLocked();

  CallbackGate gate_;  // every callback holds a pass; the destructor waits for them (callback_gate.h)
  std::mutex mutex_;
  ImuIntake imu_;
  PipelineConfig config_;
  AdapterOptions ros_;
  std::unique_ptr<Estimator> estimator_;
  std::atomic<bool> running_{false};  // false when the configuration was invalid: the nodelet stays inert

  FrameStampCheck<ImageFeaturesConstPtr> frame_time_;
  std::vector<FrameStampCheck<ImageFeaturesConstPtr>::Result> released_frames_;
  Vec3 last_gyro_ = Vec3::Zero();
  double gyro_var_ = 0.0;  // variance of one gyro reading [rad^2/s^2]
  nav_msgs::Path path_;

  // Counters for diagnostics and logs.
  std::size_t imu_count_ = 0, frames_in_ = 0, frames_out_ = 0, frames_dropped_ = 0;
  std::size_t resets_ = 0, divergences_ = 0, frames_degraded_ = 0;
  std::string divergence_message_;  // the newest divergence, shown on /diagnostics (see noteDivergenceLocked)
  ros::WallTime divergence_wall_;
  static constexpr double kDivergenceReportS = 5.0;
  EstimatorOutput last_output_;
  bool have_output_ = false;
  EstimatorOutput last_initialized_output_;  // for the calibration write-back
  bool have_initialized_output_ = false;
  std::string last_warning_;

  ros::Subscriber imu_sub_, features_sub_;
  ros::Publisher odom_pub_, odom_imu_pub_, path_pub_, points_pub_;
  ros::Publisher gyro_bias_pub_;  // the estimated gyro bias, for the front-end's rotation prediction
  ros::ServiceServer reset_srv_, write_calibration_srv_;
  ros::WallTimer diag_timer_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
};

}  // namespace mono_msckf
