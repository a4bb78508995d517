// Conversions between ROS messages and core types: the only place that knows both.
// Times: ROS stamps <-> double seconds (the core's unit).
#pragma once

#include <string>

#include <cv_bridge/cv_bridge.h>
#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <ros/time.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>

#include "mono_msckf/ImageFeatures.h"
#include "mono_msckf/core/estimator.h"
#include "mono_msckf/core/types/feature_frame.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

inline double toSec(const ros::Time& t) { return t.toSec(); }
ros::Time toRosTime(double t_s);  // never throws: clamped to the range ros::Time holds

// Raw IMU reading; the caller checks allFinite() (a NaN message is dropped, not converted).
ImuSample imuFromMsg(const sensor_msgs::Imu& msg);

void featuresToMsg(const FeatureFrame& frame, const std::string& camera_frame, ImageFeatures* msg);
// False (with *why) if width, height and step do not fit the data (cv_bridge trusts them and would
// read past the buffer).
bool imageMsgLooksValid(const sensor_msgs::Image& msg, std::string* why);
// The 8-bit gray image the front-end takes: mono8 shared as is (no copy), 8-bit color converted;
// null (with *why) for a malformed message or any other encoding. Never throws.
cv_bridge::CvImageConstPtr grayFromImageMsg(const sensor_msgs::ImageConstPtr& msg, std::string* why);

// False (with *why) if the message is malformed: non-finite coordinates, zero track length, bad gate.
bool featuresFromMsg(const ImageFeatures& msg, FeatureFrame* frame, std::string* why);

// nav_msgs/Odometry from a filter state (REP-105): pose of child (body) in the world frame with the
// 6x6 covariance [x y z rx ry rz] (world-frame rotation error, as in the filter); twist in the child
// frame: linear = R_w_b^T v_w, angular = gyro - bg, each with its covariance rotated accordingly.
// gyro_var_rad2_s2: variance of one gyro reading (noise density^2 * rate).
void stateToOdometry(const ImuState& state, const Eigen::Matrix<double, 15, 15>& P, const Vec3& gyro_rad_s,
                     double gyro_var_rad2_s2, const std::string& world_frame, const std::string& body_frame,
                     nav_msgs::Odometry* odom);
geometry_msgs::TransformStamped poseToTransform(const Quaternion& q_parent_child, const Vec3& p_child_in_parent,
                                                double t_s, const std::string& parent, const std::string& child);
void pointsToCloud(const std::vector<Vec3>& points, double t_s, const std::string& frame, sensor_msgs::PointCloud2* cloud);

}  // namespace mono_msckf
