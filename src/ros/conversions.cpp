#include "mono_msckf/ros/conversions.h"

#include <algorithm>
#include <cmath>

#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>

namespace mono_msckf {

ros::Time toRosTime(double t_s) {
  // ros::Time::fromSec throws outside [0, 2^32) s; the adapters drop such stamps before the core
  // sees them, so this clamp only keeps a message stamp from ever taking a nodelet down.
  if (!(t_s >= 0.0)) return ros::Time(0, 0);
  if (t_s >= 4294967295.0) return ros::Time(4294967295u, 0);
  ros::Time t;
  t.fromSec(t_s);
  return t;
}

ImuSample imuFromMsg(const sensor_msgs::Imu& msg) {
  ImuSample s;
  s.t_s = msg.header.stamp.toSec();
  s.gyro_rad_s = Vec3(msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z);
  s.accel_m_s2 = Vec3(msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z);
  return s;
}

bool imageMsgLooksValid(const sensor_msgs::Image& msg, std::string* why) {
  namespace enc = sensor_msgs::image_encodings;
  const std::size_t need = static_cast<std::size_t>(msg.step) * msg.height;
  bool ok = msg.width > 0 && msg.height > 0 && msg.data.size() >= need;
  if (ok && (enc::isColor(msg.encoding) || enc::isMono(msg.encoding)))
    ok = msg.step >= msg.width * static_cast<std::uint32_t>(enc::numChannels(msg.encoding) * enc::bitDepth(msg.encoding) / 8);
  if (!ok) {
    *why = std::to_string(msg.width) + "x" + std::to_string(msg.height) + ", step " + std::to_string(msg.step) + ", " +
           std::to_string(msg.data.size()) + " data bytes, encoding '" + msg.encoding + "'";
  }
  return ok;
}

cv_bridge::CvImageConstPtr grayFromImageMsg(const sensor_msgs::ImageConstPtr& msg, std::string* why) {
  namespace enc = sensor_msgs::image_encodings;
  if (!imageMsgLooksValid(*msg, why)) {
    *why = "is malformed (" + *why + ")";
    return nullptr;
  }
  try {
    if (msg->encoding == enc::MONO8) return cv_bridge::toCvShare(msg);
    if (msg->encoding == enc::BGR8 || msg->encoding == enc::RGB8 || msg->encoding == enc::BGRA8 ||
        msg->encoding == enc::RGBA8)
      return cv_bridge::toCvCopy(msg, enc::MONO8);
  } catch (const std::exception& e) {
    *why = "has encoding '" + msg->encoding + "' that could not be converted: " + e.what();
    return nullptr;
  }
  *why = "has encoding '" + msg->encoding + "', but only mono8 (or 8-bit color) is supported";
  return nullptr;
}

void featuresToMsg(const FeatureFrame& frame, const std::string& camera_frame, ImageFeatures* msg) {
  msg->header.stamp = toRosTime(frame.t_s);
  msg->header.frame_id = camera_frame;
  msg->features.resize(frame.features.size());
  for (std::size_t i = 0; i < frame.features.size(); ++i) {
    const FeatureObservation& f = frame.features[i];
    ImageFeature& m = msg->features[i];
    m.id = f.id;
    m.u = f.uv_norm.x();
    m.v = f.uv_norm.y();
    m.px_x = f.px.x();
    m.px_y = f.px.y();
    m.track_length = static_cast<std::uint32_t>(std::max(f.track_length, 0));
    m.gate = static_cast<std::uint8_t>(f.gate);
  }
  msg->max_displacement_px = frame.max_displacement_px;
  msg->num_tracked = frame.num_tracked;
  msg->detect_ms = frame.timings.detect_ms;
  msg->track_ms = frame.timings.track_ms;
  msg->ransac_ms = frame.timings.ransac_ms;
  msg->orb_gate_ms = frame.timings.orb_gate_ms;
  msg->total_ms = frame.timings.total_ms;
}

bool featuresFromMsg(const ImageFeatures& msg, FeatureFrame* frame, std::string* why) {
  FeatureFrame out;
  out.t_s = msg.header.stamp.toSec();
  out.features.reserve(msg.features.size());
  for (const ImageFeature& m : msg.features) {
    if (!std::isfinite(m.u) || !std::isfinite(m.v) || !std::isfinite(m.px_x) || !std::isfinite(m.px_y)) {
      *why = "feature " + std::to_string(m.id) + " has non-finite coordinates";
      return false;
    }
    if (m.track_length < 1 || m.gate > ImageFeature::GATE_AMBIGUOUS_INLIER) {
      *why = "feature " + std::to_string(m.id) + " has track_length 0 or an unknown gate value";
      return false;
    }
    FeatureObservation f;
    f.id = m.id;
    f.uv_norm = Eigen::Vector2d(m.u, m.v);
    f.px = Eigen::Vector2f(m.px_x, m.px_y);
    f.track_length = static_cast<int>(m.track_length);
    f.gate = static_cast<GateResult>(m.gate);
    out.features.push_back(f);
  }
  out.max_displacement_px = std::isfinite(msg.max_displacement_px) ? msg.max_displacement_px : -1.0;
  out.num_tracked = msg.num_tracked;
  out.timings.detect_ms = msg.detect_ms;
  out.timings.track_ms = msg.track_ms;
  out.timings.ransac_ms = msg.ransac_ms;
  out.timings.orb_gate_ms = msg.orb_gate_ms;
  out.timings.total_ms = msg.total_ms;
  *frame = std::move(out);
  return true;
}

void stateToOdometry(const ImuState& state, const Eigen::Matrix<double, 15, 15>& P, const Vec3& gyro_rad_s,
                     double gyro_var_rad2_s2, const std::string& world_frame, const std::string& body_frame,
                     nav_msgs::Odometry* odom) {
  odom->header.stamp = toRosTime(state.t_s);
  odom->header.frame_id = world_frame;
  odom->child_frame_id = body_frame;
  const Quaternion q = state.q_w_b.normalized();
  odom->pose.pose.position.x = state.p_b_in_w.x();
  odom->pose.pose.position.y = state.p_b_in_w.y();
  odom->pose.pose.position.z = state.p_b_in_w.z();
  odom->pose.pose.orientation.w = q.w();
  odom->pose.pose.orientation.x = q.x();
  odom->pose.pose.orientation.y = q.y();
  odom->pose.pose.orientation.z = q.z();

  // Pose covariance, ROS order [x y z rx ry rz]: position block kErrPos, rotation block kErrTheta.
  Eigen::Matrix<double, 6, 6> Cp;
  Cp.topLeftCorner<3, 3>() = P.block<3, 3>(kErrPos, kErrPos);
  Cp.topRightCorner<3, 3>() = P.block<3, 3>(kErrPos, kErrTheta);
  Cp.bottomLeftCorner<3, 3>() = P.block<3, 3>(kErrTheta, kErrPos);
  Cp.bottomRightCorner<3, 3>() = P.block<3, 3>(kErrTheta, kErrTheta);

  // Twist in the body frame (REP-105: twist is in child_frame_id).
  const Mat3 R_b_w = q.toRotationMatrix().transpose();
  const Vec3 v_b = R_b_w * state.v_b_in_w;
  const Vec3 w_b = gyro_rad_s - state.bg_rad_s;
  Eigen::Matrix<double, 6, 6> Ct = Eigen::Matrix<double, 6, 6>::Zero();
  // v_b = R^T v_w: cov = R^T P_vv R (the rotation-error contribution is second order at hover and
  // omitted); w_b = gyro - bg: cov = P_bg + reading noise.
  Ct.topLeftCorner<3, 3>() = R_b_w * P.block<3, 3>(kErrVel, kErrVel) * R_b_w.transpose();
  Ct.bottomRightCorner<3, 3>() = P.block<3, 3>(kErrBg, kErrBg) + gyro_var_rad2_s2 * Mat3::Identity();
  odom->twist.twist.linear.x = v_b.x();
  odom->twist.twist.linear.y = v_b.y();
  odom->twist.twist.linear.z = v_b.z();
  odom->twist.twist.angular.x = w_b.x();
  odom->twist.twist.angular.y = w_b.y();
  odom->twist.twist.angular.z = w_b.z();
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) {
      odom->pose.covariance[6 * r + c] = Cp(r, c);
      odom->twist.covariance[6 * r + c] = Ct(r, c);
    }
}

geometry_msgs::TransformStamped poseToTransform(const Quaternion& q_parent_child, const Vec3& p_child_in_parent,
                                                double t_s, const std::string& parent, const std::string& child) {
  geometry_msgs::TransformStamped tf;
  tf.header.stamp = toRosTime(t_s);
  tf.header.frame_id = parent;
  tf.child_frame_id = child;
  const Quaternion q = q_parent_child.normalized();
  tf.transform.translation.x = p_child_in_parent.x();
  tf.transform.translation.y = p_child_in_parent.y();
  tf.transform.translation.z = p_child_in_parent.z();
  tf.transform.rotation.w = q.w();
  tf.transform.rotation.x = q.x();
  tf.transform.rotation.y = q.y();
  tf.transform.rotation.z = q.z();
  return tf;
}

void pointsToCloud(const std::vector<Vec3>& points, double t_s, const std::string& frame, sensor_msgs::PointCloud2* cloud) {
  cloud->header.stamp = toRosTime(t_s);
  cloud->header.frame_id = frame;
  sensor_msgs::PointCloud2Modifier mod(*cloud);
  mod.setPointCloud2FieldsByString(1, "xyz");
  mod.resize(points.size());
  cloud->height = 1;
  cloud->width = static_cast<std::uint32_t>(points.size());
  // An iterator over an empty cloud takes data.front() of an empty vector (undefined behaviour: UBSan
  // stopped the nodelet manager on the first frame without points).
  if (points.empty()) return;
  sensor_msgs::PointCloud2Iterator<float> x(*cloud, "x"), y(*cloud, "y"), z(*cloud, "z");
  for (const Vec3& p : points) {
    *x = static_cast<float>(p.x());
    *y = static_cast<float>(p.y());
    *z = static_cast<float>(p.z());
    ++x;
    ++y;
    ++z;
  }
}

}  // namespace mono_msckf
