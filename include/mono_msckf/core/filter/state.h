// Filter state (paper eq. 76) and the layout of its error-state covariance (eq. 77).
//
// Error-state order:
//   [ dtheta dv dp dbg dba | dtheta_bc dp_c_in_b | dtheta_cam | dt_d | landmark_1 (dp) ... | clone_1 (dtheta dp) ... ]
//     0      3  6  9   12     15        18          21           21+n   landmarkStart()        cloneStart()
//   (15, +6 if extrinsics, +n if intrinsics, +1 if t_d estimated, +3 per landmark)
//  * IMU and clone rotation errors are world-frame (left) errors: R_true = (I + [dtheta x]) R_est
//    (math/quaternion.h).
//  * Extrinsic rotation error is a BODY-frame (left) error of R_b_c: R_b_c_true = (I + [dtheta_bc x])
//    R_b_c_est, i.e. q_b_c_true = dq(dtheta_bc) (x) q_b_c_est. p_c_in_b is additive.
//  * A clone is the IMU (body) pose at an image timestamp; the camera pose follows from the
//    extrinsics, so extrinsic errors enter every camera pose through the measurement Jacobian.
//  * t_d is the camera-IMU time offset [s] left after the configured timeshift_cam_imu: an image
//    stamped t_cam was taken at IMU time t_cam + t_d (Kalibr's sign). dt_d is additive. The camera
//    measurement does not depend on t_d directly: a clone is the body pose at t_cam + t_d, so at
//    augmentation it inherits d(pose)/d(t_d) = (R_w_b omega_b, v) and its correlation with t_d
//    (filter/augment.h); the update then moves t_d through that correlation.
//  * dtheta_cam: additive error of the camera calibration theta = [fx fy cx cy d0..d3]
//    (camera/camera_model.h), n = camera.numParameters() (4 without distortion, else 8).
//  * A landmark (SLAM feature, filter/landmark_update.h) is a point in world coordinates with an additive
//    error. Landmarks sit before the clones so that a new clone, added every frame, is appended at the
//    end; a landmark is inserted (rarely) in the middle.
//  * When extrinsics (or intrinsics, or t_d) are fixed, their columns do not exist and the following blocks move up.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/camera/camera_model.h"
#include "mono_msckf/core/types/extrinsics.h"
#include "mono_msckf/core/imu/imu_types.h"

namespace mono_msckf {

struct Clone {
  std::uint64_t id = 0;     // frame index, strictly increasing along the window
  double t_s = 0.0;         // image time
  Quaternion q_w_b;
  Vec3 p_b_in_w = Vec3::Zero();
  // First estimate (the predicted pose at augmentation, never updated): the linearization point
  // of the measurement Jacobians when first-estimate Jacobians (FEJ) are enabled.
  Quaternion q_w_b_fej;
  Vec3 p_b_in_w_fej = Vec3::Zero();
};

// A long-tracked feature kept in the state (SLAM feature, filter/landmark_update.h).
struct Landmark {
  std::uint64_t id = 0;             // the front-end track id
  Vec3 p_in_w = Vec3::Zero();
  Vec3 p_in_w_fej = Vec3::Zero();   // estimate at creation: the FEJ linearization point
};

struct FilterState {
  ImuState imu;
  Extrinsics extrinsics;
  bool estimate_extrinsics = true;
  CameraModel camera;          // the calibration the camera measurements are modelled with
  bool estimate_intrinsics = false;
  double time_offset_s = 0.0;  // t_d: stays 0 when not estimated
  bool estimate_time_offset = false;
  std::vector<Landmark> landmarks;  // in the order of their columns
  std::vector<Clone> clones;   // oldest first
  Eigen::MatrixXd P;           // error-state covariance, dim() x dim()
  // FEJ: velocity and position of the IMU at imu.t_s as predicted before the last update; the
  // next propagation linearizes Phi_v_theta, Phi_p_theta about them (filter/augment.h).
  bool use_fej = false;
  Vec3 v_fej = Vec3::Zero();
  Vec3 p_fej = Vec3::Zero();

  int extrinsicIndex() const { return kImuErrorDim; }            // valid only if estimate_extrinsics
  int intrinsicIndex() const { return kImuErrorDim + (estimate_extrinsics ? 6 : 0); }  // if estimated
  int intrinsicDim() const { return estimate_intrinsics ? camera.numParameters() : 0; }
  int timeOffsetIndex() const { return intrinsicIndex() + intrinsicDim(); }  // if estimated
  int landmarkStart() const { return timeOffsetIndex() + (estimate_time_offset ? 1 : 0); }
  int landmarkIndex(int k) const { return landmarkStart() + 3 * k; }
  int cloneStart() const { return landmarkStart() + 3 * static_cast<int>(landmarks.size()); }
  int cloneIndex(int k) const { return cloneStart() + 6 * k; }   // dtheta of clone k, dp at +3
  int dim() const { return cloneStart() + 6 * static_cast<int>(clones.size()); }
  // Index of the clone with this id, or -1 (clones are sorted by id).
  int findClone(std::uint64_t id) const;
  // Index of the landmark of this track id, or -1.
  int findLandmark(std::uint64_t id) const;
  bool consistent() const { return P.rows() == dim() && P.cols() == dim(); }
};

// Camera pose of a clone: R_w_c = R_w_b R_b_c, p_c_in_w = p_b_in_w + R_w_b p_c_in_b.
struct CameraPose {
  Mat3 R_w_c;
  Vec3 p_c_in_w;
};
CameraPose cameraPose(const Clone& c, const Extrinsics& e);

// Applies an error-state correction dx (size dim()) to the nominal state (Hamilton, world-frame
// rotation error for IMU and clones, body-frame for the extrinsic rotation, additive intrinsics
// and t_d).
void injectErrorState(const Eigen::VectorXd& dx, FilterState* s);

// Removes clone k: its rows and columns leave the covariance.
void removeClone(int k, FilterState* s);

// Appends landmark l after the last landmark (before the clones) with its cross-covariance P_lx
// (3 x dim(), the columns of the state before the insertion) and covariance P_ll; the clone
// columns move 3 to the right.
void insertLandmark(const Landmark& l, const Eigen::MatrixXd& P_lx, const Mat3& P_ll, FilterState* s);

// Removes (marginalizes) landmark k: its rows and columns leave the covariance.
void removeLandmark(int k, FilterState* s);
// Removes the landmarks at these indices (any order; a repeat counts once) with one copy of the covariance.
void removeLandmarks(std::vector<int> ks, FilterState* s);

}  // namespace mono_msckf
