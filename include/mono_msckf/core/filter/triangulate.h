// Feature triangulation from all its observations in the window: a linear least-squares guess,
// then Levenberg-Marquardt on the anchored inverse depth (alpha, beta, rho) with the point in the
// anchor (first) camera = [alpha, beta, 1] / rho. Inverse depth keeps far points well conditioned.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/filter/state.h"

namespace mono_msckf {

enum class TriangulationResult {
  kOk,
  kTooFewObservations,    // fewer than 2
  kSmallParallax,         // largest angle between the rays below min_parallax_rad
  kDegenerate,            // linear system ill-conditioned (rays nearly parallel or coincident)
  kNegativeDepth,         // behind (or too close to) one of the observing cameras
  kTooFar,                // beyond max_depth_m in the anchor camera
  kLargeReprojectionError,
  kNotConverged,          // refinement diverged (cost increased to non-finite)
};
const char* toString(TriangulationResult r);

struct TriangulationOptions {
  double min_parallax_rad = 0.01;   // largest ray angle between two observations
  double min_depth_m = 0.2;         // in every observing camera
  double max_depth_m = 60.0;
  double max_reprojection_px = 3.0; // rms reprojection error after refinement
  int max_iterations = 10;
  double focal_px = 460.0;          // converts max_reprojection_px to normalized units; the estimator
                                    //   fills it from the calibration (not a key)
  double maxReprojectionNormalized() const { return max_reprojection_px / focal_px; }
};
// Keys (under estimator/) and checks of every field but focal_px (config/option_list.h).
const OptionList<TriangulationOptions>& triangulationOptionList();

struct TriangulationOutput {
  Vec3 p_in_w = Vec3::Zero();
  double rms_reprojection = 0.0;   // normalized units
  double parallax_rad = 0.0;
  int iterations = 0;
};

TriangulationResult triangulate(const std::vector<CameraPose>& cams,
                                const std::vector<Eigen::Vector2d>& uv,
                                const TriangulationOptions& opt, TriangulationOutput* out);

}  // namespace mono_msckf
