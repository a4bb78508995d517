// ImageProcessorNodelet: the front-end adapter. Camera image + IMU in; ImageFeatures on `features`
// and a debug image on `tracking_image` (only drawn when someone subscribes) out.
//
// Threading: like MsckfNodelet, multi-threaded handles and ONE mutex (mutex_) that guards the
// Frontend and all state; image callbacks hold it for their whole body, IMU callbacks hand their
// sample over through the ImuIntake and take mutex_ only if it is free (see imu_intake.h). An image waits in the same
// queue as the filter's frames (core/imu/imu_wait_queue.h: estimator/max_frame_imu_wait_s,
// estimator/max_pending_frames) until the IMU covers its timestamp, so the gyro prediction sees the
// same samples as in the offline runner whatever the thread timing; one that waited too long is
// tracked without the IMU (logged); beyond max_pending_frames the oldest is dropped (counted).
#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <string>

#include <cv_bridge/cv_bridge.h>
#include <image_transport/image_transport.h>
#include <nodelet/nodelet.h>

#include "mono_msckf/core/imu/imu_wait_queue.h"
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <geometry_msgs/Vector3Stamped.h>
#include <sensor_msgs/Imu.h>

#include "mono_msckf/core/config/pipeline_config.h"
#include "mono_msckf/core/frontend/gyro_bias_feedback.h"
#include "mono_msckf/ros/adapter_options.h"
#include "mono_msckf/ros/callback_gate.h"
#include "mono_msckf/ros/imu_intake.h"
#include "mono_msckf/ros/frame_stamp_check.h"

namespace mono_msckf {

class ImageProcessorNodelet : public nodelet::Nodelet {
 public:
  ImageProcessorNodelet() = default;
  ~ImageProcessorNodelet() override;

 private:
  struct PendingImage {
    double t_s = 0.0;  // IMU time (camera stamp + timeshift)
    std_msgs::Header header;
    cv_bridge::CvImageConstPtr image;
  };

  void onInit() override;
  void imuCallback(const sensor_msgs::ImuConstPtr& msg);
  void gyroBiasCallback(const geometry_msgs::Vector3StampedConstPtr& msg);
  void imageCallback(const sensor_msgs::ImageConstPtr& msg);

  // With mutex_ held.
  void imageLocked(const sensor_msgs::ImageConstPtr& msg);
  void drainImuLocked();
  void handleImuLocked(const ImuStreamCheck::Result& r);
  void processReadyLocked();
  void processLocked(const PendingImage& p);
  void restartLocked(const std::string& why);

  CallbackGate gate_;  // every callback holds a pass; the destructor waits for them (callback_gate.h)
  std::mutex mutex_;
  ImuIntake imu_;
  PipelineConfig config_;
  AdapterOptions ros_;
  std::unique_ptr<Frontend> frontend_;
  std::atomic<bool> running_{false};

  FrameStampCheck<PendingImage> image_time_;
  std::vector<FrameStampCheck<PendingImage>::Result> released_;
  ImuWaitQueue<PendingImage> pending_{1, 1.0};  // sized from the config in onInit()
  std::size_t images_in_ = 0, images_dropped_ = 0, restarts_ = 0, frontend_errors_ = 0;
  std::size_t images_processed_ = 0;

  std::unique_ptr<image_transport::ImageTransport> it_;
  image_transport::Subscriber image_sub_;
  image_transport::Publisher debug_pub_;
  ros::Subscriber imu_sub_;
  ros::Subscriber gyro_bias_sub_;
  // The back-end's gyro bias (MsckfNodelet's gyro_bias topic, stamped with its frame's time) with
  // the lag the offline runner uses too; its own lock: the callback must not wait for a frame.
  std::mutex gyro_bias_mutex_;
  GyroBiasFeedback gyro_bias_;
  std::size_t gyro_bias_msgs_ = 0;
  ros::Publisher features_pub_;
};

}  // namespace mono_msckf
