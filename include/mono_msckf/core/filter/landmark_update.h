// SLAM features (issue 11 item 2): long-tracked points kept in the filter state (filter/state.h).
//
// Life of a landmark (driven by the estimator):
//  * Created from a track still tracked at max_track_length while fewer than max_slam_features
//    exist. The track's triangulated point and its observations up to the previous frame (the
//    refined rule's set) give its system r = H_x dx + H_f df + n. With H_f = Q [R_f; 0], the three
//    rows Q1' initialize the point (initializeLandmark) and the rows Q2' (the left nullspace)
//    update the state as any MSCKF feature's do. Their noises are independent (Q is orthogonal),
//    so no observation counts twice.
//  * Updated with its observation in each new frame (buildLandmarkObservation: two rows, no
//    nullspace), gated like an MSCKF feature.
//  * Marginalized (removeLandmark) when its track is lost or an observation fails the gate.
//  * Allowed to wander: each frame adds (slam_point_drift_px / f * distance)^2 to the point's
//    variance. A track's error is not white: KLT's subpixel bias changes with the view, and a corner
//    may not be a fixed point (an occlusion T-junction). An MSCKF window re-triangulates its point and
//    absorbs most of such an error, but a landmark kept for hundreds of frames would pass it to the
//    pose. Measured without the random walk: over-confident on the rendered motions (NEES up to 20)
//    and on the feature simulation with such errors (test_landmark_update).
//
// Representation: a world point with an additive error. An anchored inverse depth would have to be
// re-anchored whenever its anchor clone leaves the window (every max_clones frames); landmarks here
// come only from tracks that passed the triangulation checks (parallax, depth range, reprojection)
// over a full track length, so their depth is well determined and the world point's model is close
// to linear over the update.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/filter/state.h"
#include "mono_msckf/core/filter/update.h"

namespace mono_msckf {

// Adds the landmark of track id at p_f_in_w from the rows init (noise sigma2 I): with
// r1 = H_x dx + R_f df + n1, df = R_f^-1 (r1 - H_x dx - n1), so
//   p = p_f + R_f^-1 r1,   P_lx = -R_f^-1 H_x P_x.,   P_ll = R_f^-1 (H_x P_xx H_x' + sigma2 I) R_f^-T.
// The landmark columns are inserted at the old cloneStart(): every column index from there on moves
// 3 to the right (shiftColumns). False (nothing done) if R_f is singular, the result not finite, or
// the point's std (sqrt of the trace of P_ll) exceeds max_relative_std times its distance from
// p_cam_in_w: a world point whose depth is that uncertain is too far from linear for the filter.
bool initializeLandmark(std::uint64_t id, const Vec3& p_f_in_w, const LandmarkInit& init, double sigma2,
                        const Vec3& p_cam_in_w, double max_relative_std, FilterState* s);

// The two whitened rows of landmark k seen at uv (normalized, undistorted under s.camera) in
// clone k_clone, over [extrinsics, intrinsics (if estimated), clone, landmark]. With FEJ the
// Jacobians are taken at the clone's and the landmark's first estimates. False if the point is not
// in front of the camera.
bool buildLandmarkObservation(const FilterState& s, int landmark_k, int k_clone, const Eigen::Vector2d& uv,
                              ProjectedFeature* out);

// Column blocks at or after column `from` move by delta (a landmark inserted before them).
void shiftColumns(int from, int delta, std::vector<ColumnBlock>* blocks);

}  // namespace mono_msckf
