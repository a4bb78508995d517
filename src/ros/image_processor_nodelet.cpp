#include "mono_msckf/ros/image_processor_nodelet.h"

#include <sstream>
#include <stdexcept>

#include <pluginlib/class_list_macros.hpp>
#include <sensor_msgs/image_encodings.h>

#include "mono_msckf/ImageFeatures.h"
#include "mono_msckf/ros/conversions.h"
#include "mono_msckf/ros/ros_param_source.h"

namespace mono_msckf {
namespace enc = sensor_msgs::image_encodings;

ImageProcessorNodelet::~ImageProcessorNodelet() {
  // No new deliveries, then wait for the callbacks still running (callback_gate.h).
  image_sub_.shutdown();
  imu_sub_.shutdown();
  gyro_bias_sub_.shutdown();
  gate_.close();
}

void ImageProcessorNodelet::onInit() {
  ros::NodeHandle& nh = getMTNodeHandle();
  ros::NodeHandle& pnh = getMTPrivateNodeHandle();
  // No callback runs before running_ is set (last line): onInit needs no lock, and must not hold
  // mutex_ while it creates ROS entities (their internal locks would then be ordered both ways
  // against mutex_ with the diagnostics timer; ThreadSanitizer reports it).

  std::string errors;
  if (!loadRosConfig(pnh, &config_, &ros_, &errors)) {
    std::istringstream lines(errors);
    for (std::string line; std::getline(lines, line);) NODELET_FATAL("%s", line.c_str());
    NODELET_FATAL("invalid configuration: ImageProcessorNodelet does not run (fix the parameters above)");
    return;
  }
  frontend_ = makeFrontend(config_);
  pending_ = ImuWaitQueue<PendingImage>(config_.estimator.max_pending_frames, config_.estimator.max_frame_imu_wait_s);
  image_time_.setTimeOptions(ros_.timeGuard());
  imu_.configure(static_cast<std::size_t>(ros_.imu_inbox_capacity), ros_.timeGuard(), config_.imu_rate_hz);

  features_pub_ = nh.advertise<ImageFeatures>("features", 50);
  it_.reset(new image_transport::ImageTransport(nh));
  debug_pub_ = it_->advertise("tracking_image", 2);
  imu_sub_ = nh.subscribe("imu", static_cast<uint32_t>(ros_.imu_queue_size), &ImageProcessorNodelet::imuCallback, this,
                          ros::TransportHints().tcpNoDelay());
  gyro_bias_sub_ = nh.subscribe("gyro_bias", 10, &ImageProcessorNodelet::gyroBiasCallback, this);
  image_sub_ = it_->subscribe("image", static_cast<uint32_t>(ros_.image_queue_size),
                              &ImageProcessorNodelet::imageCallback, this);
  running_ = true;
  NODELET_INFO("ImageProcessorNodelet running: image on %s (%dx%d expected), imu on %s; publishing %s",
               image_sub_.getTopic().c_str(), config_.camera.width_px, config_.camera.height_px,
               imu_sub_.getTopic().c_str(), features_pub_.getTopic().c_str());
}

void ImageProcessorNodelet::restartLocked(const std::string& why) {
  NODELET_WARN("front-end restarted: %s", why.c_str());
  // A new Frontend: its IMU buffer holds samples from the old timeline and would refuse the new ones.
  // The stream checks follow the stamps themselves and are kept (see MsckfNodelet::resetLocked).
  frontend_ = makeFrontend(config_);
  pending_.clear();
  ++restarts_;
}

void ImageProcessorNodelet::imuCallback(const sensor_msgs::ImuConstPtr& msg) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass || !running_) return;
  imu_.push(imuFromMsg(*msg));
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;  // a frame is being processed: it drains the inbox before releasing
  processReadyLocked();
}

void ImageProcessorNodelet::gyroBiasCallback(const geometry_msgs::Vector3StampedConstPtr& msg) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass) return;
  const Vec3 bg(msg->vector.x, msg->vector.y, msg->vector.z);
  if (!bg.allFinite()) return;  // the back-end never publishes one; a foreign publisher might
  std::lock_guard<std::mutex> lock(gyro_bias_mutex_);
  gyro_bias_.addEstimate(msg->header.stamp.toSec(), bg);
  if (++gyro_bias_msgs_ == 1)
    NODELET_INFO("gyro bias from the back-end: %.4f %.4f %.4f rad/s (rotation prediction corrected from now on)", bg.x(),
                 bg.y(), bg.z());
}

void ImageProcessorNodelet::drainImuLocked() {
  const std::size_t lost = imu_.drain([this](const ImuStreamCheck::Result& r) { handleImuLocked(r); });
  if (lost > 0)
    NODELET_ERROR_THROTTLE(1.0, "IMU inbox full (the front-end stalled?): %zu oldest samples dropped, %zu in total",
                           lost, imu_.overflowTotal());
}

void ImageProcessorNodelet::handleImuLocked(const ImuStreamCheck::Result& r) {
  if (!r.message.empty()) NODELET_WARN_THROTTLE(1.0, "%s", r.message.c_str());
  if (r.action == ImuStreamCheck::Action::kDrop) return;
  if (r.action == ImuStreamCheck::Action::kRestart) restartLocked(r.message);
  frontend_->addImu(r.sample);
}

void ImageProcessorNodelet::imageCallback(const sensor_msgs::ImageConstPtr& msg) {
  const CallbackGate::Pass pass = gate_.enter();
  if (!pass || !running_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    imageLocked(msg);
  }
  // IMU that arrived while the image was processed and found the mutex taken.
  while (imu_.waiting()) {
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    if (!lock.owns_lock()) break;  // the holder drains it
    processReadyLocked();
  }
}

void ImageProcessorNodelet::imageLocked(const sensor_msgs::ImageConstPtr& msg) {
  ++images_in_;
  PendingImage p;
  p.header = msg->header;
  p.t_s = msg->header.stamp.toSec() + config_.timeshift_cam_imu_s;
  if (!(p.t_s > 0.0)) {
    ++images_dropped_;
    NODELET_ERROR_THROTTLE(2.0, "image stamp %.6f + timeshift_cam_imu %.6f s is not a positive time: dropped",
                           msg->header.stamp.toSec(), config_.timeshift_cam_imu_s);
    return;
  }
  std::string why;
  p.image = grayFromImageMsg(msg, &why);
  if (!p.image) {
    ++images_dropped_;
    // One throttle per kind of fault: a burst of one kind must not hide another.
    if (why.rfind("is malformed", 0) == 0)
      NODELET_ERROR_THROTTLE(2.0, "image at %.6f %s: dropped", p.t_s, why.c_str());
    else
      NODELET_ERROR_THROTTLE(2.0, "image at %.6f %s: dropped", p.t_s, why.c_str());
    return;
  }
  if (p.image->image.cols != config_.camera.width_px || p.image->image.rows != config_.camera.height_px) {
    ++images_dropped_;
    NODELET_ERROR_THROTTLE(2.0, "image at %.6f is %dx%d but camera/resolution is %dx%d: dropped", p.t_s,
                           p.image->image.cols, p.image->image.rows, config_.camera.width_px, config_.camera.height_px);
    return;
  }
  released_.clear();
  image_time_.push(p, p.t_s, imu_.check().restarts(), config_.camera.rate_hz, &released_);
  using A = FrameStampCheck<PendingImage>::Action;
  for (const auto& r : released_) {
    switch (r.action) {
      case A::kRestart:
        restartLocked("image " + r.message);
        break;
      case A::kAfterImuRestart:
        NODELET_WARN("image %s", r.message.c_str());
        break;
      case A::kDrop:
        ++images_dropped_;
        NODELET_WARN_THROTTLE(1.0, "image %s (a bag whose record order differs from its stamps?)", r.message.c_str());
        continue;
      case A::kUse:
        // A jump ahead is a camera outage with the IMU going on: the front-end drops its stale
        // tracks itself (frontend/max_frame_gap_s).
        if (!r.message.empty()) NODELET_WARN("image %s", r.message.c_str());
        if (r.missing > 0)
          NODELET_WARN("%d image(s) missing before %.3f (gap %.3f s; %zu in total): dropped by the subscriber queue "
                       "or the driver",
                       r.missing, r.t_s, r.gap_s, image_time_.missing());
        break;
    }
    pending_.push(r.item, r.item.t_s);
  }
  processReadyLocked();
}

void ImageProcessorNodelet::processReadyLocked() {
  // The IMU is drained whether or not an image waits (the inbox must never wait for an image), and
  // per image: what arrived while one was processed counts for the next (a restart inside clears the
  // queue: the stamp is read first).
  if (pending_.empty()) drainImuLocked();
  auto covered = [this](const PendingImage& p) {
    const double t_s = p.t_s;
    drainImuLocked();
    return imu_.check().hasStamp() && imu_.check().lastStamp() >= t_s;
  };
  pending_.release(covered, [this](PendingImage&& p, ImuWaitRelease why) {
    if (why == ImuWaitRelease::kOverflow) {
      ++images_dropped_;
      NODELET_WARN_THROTTLE(1.0, "image at %.6f dropped: no IMU up to its time and the wait queue is full", p.t_s);
      return;
    }
    if (why == ImuWaitRelease::kWaitedTooLong)
      NODELET_WARN_THROTTLE(1.0, "image at %.6f processed without IMU up to its time (IMU late or missing)", p.t_s);
    processLocked(p);
  });
}

void ImageProcessorNodelet::processLocked(const PendingImage& p) {
  FeatureFrame frame;
  std::string warning;
  bool ok = false;
  try {
    if (static_cast<int>(++images_processed_) == ros_.test_throw_at_image)
      throw std::runtime_error("fault injected by ros/test_throw_at_image");
    {
      std::lock_guard<std::mutex> lock(gyro_bias_mutex_);
      frontend_->setGyroBias(gyro_bias_.biasForFrame(p.t_s));
    }
    ok = frontend_->process(p.image->image, p.t_s, &frame, &warning);
  } catch (const std::exception& e) {
    // An OpenCV or allocation failure inside the front-end must not take the manager down; its
    // tracks may be half updated, so it starts afresh.
    ++images_dropped_;
    ++frontend_errors_;
    NODELET_ERROR("front-end failed on the image at %.6f (%s): image dropped", p.t_s, e.what());
    restartLocked("front-end exception");
    return;
  }
  if (!ok) {
    ++images_dropped_;
    NODELET_WARN_THROTTLE(1.0, "image at %.6f refused by the front-end: %s", p.t_s, warning.c_str());
    return;
  }
  if (!warning.empty()) NODELET_WARN_THROTTLE(1.0, "front-end at %.6f: %s", p.t_s, warning.c_str());
  // The message carries the camera stamp; the back-end applies the same timeshift.
  frame.t_s = p.header.stamp.toSec();
  ImageFeaturesPtr msg(new ImageFeatures);
  featuresToMsg(frame, ros_.camera_frame, msg.get());
  msg->header.stamp = p.header.stamp;
  features_pub_.publish(msg);  // shared pointer: zero-copy to MsckfNodelet in the same manager

  if (debug_pub_.getNumSubscribers() > 0) {
    cv_bridge::CvImage dbg(p.header, enc::BGR8, drawFrontendDebug(p.image->image, frontend_->debug()));
    dbg.header.frame_id = ros_.camera_frame;
    debug_pub_.publish(dbg.toImageMsg());
  }
}

}  // namespace mono_msckf

PLUGINLIB_EXPORT_CLASS(mono_msckf::ImageProcessorNodelet, nodelet::Nodelet)
