// The front-end's output for one image, and the back-end's input: the contract between the two
// nodelets (msg/FeatureFrame.msg mirrors it field by field).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace mono_msckf {

// Result of the ORB-descriptor gate for a tracked feature (paper section 5).
enum class GateResult : std::uint8_t { kNew = 0, kInlier = 1, kAmbiguousInlier = 2 };

struct FeatureObservation {
  std::uint64_t id = 0;                          // stable track id, never reused
  Eigen::Vector2d uv_norm = Eigen::Vector2d::Zero();  // undistorted normalized coords (x/z, y/z), camera frame
  Eigen::Vector2f px = Eigen::Vector2f::Zero();  // raw (distorted) pixel position
  int track_length = 1;                          // frames this id has been seen in, this one included
  GateResult gate = GateResult::kNew;
};

// Per-stage wall times of one frame, milliseconds.
struct FrontendTimings {
  double detect_ms = 0.0;
  double track_ms = 0.0;
  double ransac_ms = 0.0;
  double orb_gate_ms = 0.0;
  double total_ms = 0.0;
};

struct FeatureFrame {
  double t_s = 0.0;                              // image timestamp, seconds
  std::vector<FeatureObservation> features;
  // Largest pixel displacement of the features tracked from the previous frame (for still-scene
  // detection, paper Algorithm 1); negative when nothing was tracked.
  double max_displacement_px = -1.0;
  int num_tracked = 0;                           // features carried over from the previous frame
  FrontendTimings timings;
};

}  // namespace mono_msckf
