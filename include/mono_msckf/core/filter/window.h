// Feature tracks over the clone window, the refined triangulation mechanism of paper 6.3, and
// window pruning.
//
// Refined mechanism:
//  * a track that is lost (absent from the newest frame) is used with all its observations, then
//    forgotten;
//  * a track still tracked that reaches max_track_length is used WITHOUT its newest observation;
//    if that succeeds the track restarts from the newest observation (so consecutive updates
//    never share an observation: no information is counted twice);
//  * if a still-tracked track fails triangulation it is kept and tried again at the next frame
//    (slow motion: one more frame of parallax may be enough).
//
// Pruning (window full): kOldest removes the oldest clone; kKeyframe removes the second-newest
// clone when it moved less than a threshold from the clone before it (hovering), the oldest
// otherwise. Observations in a removed clone are dropped from their tracks. With
// max_track_length <= max_clones, kOldest never drops an unused observation: any track still alive
// in the oldest clone has already been used at its max length. test_filter_window measures both
// policies on the feature-level simulation (6 seeds x 20 s, FEJ on): at normal speed both give
// ~0.04 m RMS; in slow motion (5x slower, ~1 cm per frame) kOldest gives 0.67 m and kKeyframe 0.50 m
// (FEJ off: 0.57 / 0.41; the window keeps longer baselines when hovering), so kKeyframe is the default.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "mono_msckf/core/config/option_list.h"
#include "mono_msckf/core/filter/state.h"
#include "mono_msckf/core/types/feature_frame.h"

namespace mono_msckf {

// Which clone leaves the window when it is full (the measurement behind the default is above).
enum class PruningPolicy { kOldest, kKeyframe };
const char* toString(PruningPolicy p);

struct WindowOptions {
  int max_clones = 20;                       // window size N (clones)
  PruningPolicy pruning = PruningPolicy::kKeyframe;
  double keyframe_min_translation_m = 0.05;  // kKeyframe: a clone closer than this and
  double keyframe_min_rotation_rad = 0.035;  //   turned less than this is redundant
};
// Keys (under estimator/) and checks (config/option_list.h).
const OptionList<WindowOptions>& windowOptionList();

struct FeatureTrack {
  std::uint64_t id = 0;
  std::vector<std::uint64_t> clone_ids;      // oldest first
  std::vector<Eigen::Vector2d> uv;           // normalized undistorted coordinates (front-end calibration)
  std::vector<Eigen::Vector2d> px;           // raw pixels: re-undistorted when the intrinsics move
  bool seen_in_newest = false;
};

// A track selected for an update, and how much of it to use.
struct UpdateCandidate {
  std::uint64_t id = 0;
  bool lost = false;          // lost: use all and erase; else use all but the newest observation
};

class FeatureMap {
 public:
  explicit FeatureMap(std::size_t max_tracks = 3000) : max_tracks_(max_tracks) {}

  // Appends the frame's observations under clone clone_id and marks which tracks were seen.
  void addFrame(std::uint64_t clone_id, const FeatureFrame& frame);
  // The refined mechanism above. Candidates: lost tracks first, then tracks at max length (each
  // group longest first), so a capped update defers only tracks that can still be used later.
  void selectCandidates(int min_track_length, int max_track_length, std::vector<UpdateCandidate>* out) const;
  // After an update attempt: lost tracks are erased; a still-tracked one that was used restarts
  // from its newest observation; one that failed is kept (retried next frame).
  void finish(const UpdateCandidate& c, bool used);
  // Drops the observations of a removed clone; tracks left empty are erased.
  void removeClone(std::uint64_t clone_id);

  const FeatureTrack* find(std::uint64_t id) const;
  // Forgets a track (it became a SLAM feature: its observations go to the landmark from now on).
  void erase(std::uint64_t id) { tracks_.erase(id); }
  std::size_t size() const { return tracks_.size(); }
  void clear() { tracks_.clear(); }

 private:
  std::unordered_map<std::uint64_t, FeatureTrack> tracks_;
  std::size_t max_tracks_;
};

// Index of the clone to remove when the window holds more than max_clones, or -1.
int selectCloneToRemove(const FilterState& s, const WindowOptions& opt);

}  // namespace mono_msckf
