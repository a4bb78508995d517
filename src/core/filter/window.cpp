#include "mono_msckf/core/filter/window.h"

#include <algorithm>

namespace mono_msckf {

const char* toString(PruningPolicy p) {
  switch (p) {
    case PruningPolicy::kOldest: return "oldest";
    case PruningPolicy::kKeyframe: return "keyframe";
  }
  return "unknown";
}

const OptionList<WindowOptions>& windowOptionList() {
  using O = WindowOptions;
  static const OptionList<O> list = [] {
    OptionList<O> l;
    l.add("max_clones", &O::max_clones, checks::atLeast(3), "count", "window size: camera clones kept")
        .addEnum<PruningPolicy>("pruning", &O::pruning,
                                {{"oldest", PruningPolicy::kOldest}, {"keyframe", PruningPolicy::kKeyframe}},
                                "which clone leaves a full window (measured in test_filter_window)")
        .add("keyframe_min_translation_m", &O::keyframe_min_translation_m, checks::positive<double>(), "m",
             "keyframe pruning: a clone closer than this ...")
        .add("keyframe_min_rotation_rad", &O::keyframe_min_rotation_rad, checks::positive<double>(), "rad",
             "... and turned less than this is redundant");
    return l;
  }();
  return list;
}

void FeatureMap::addFrame(std::uint64_t clone_id, const FeatureFrame& frame) {
  for (auto& kv : tracks_) kv.second.seen_in_newest = false;
  for (const FeatureObservation& o : frame.features) {
    if (!o.uv_norm.allFinite()) continue;
    auto it = tracks_.find(o.id);
    if (it == tracks_.end()) {
      if (tracks_.size() >= max_tracks_) continue;  // bounded: a flood of ids cannot grow memory
      it = tracks_.emplace(o.id, FeatureTrack()).first;
      it->second.id = o.id;
    }
    FeatureTrack& t = it->second;
    if (t.seen_in_newest) continue;  // duplicate id within one frame: keep the first
    t.clone_ids.push_back(clone_id);
    t.uv.push_back(o.uv_norm);
    t.px.push_back(o.px.cast<double>());
    t.seen_in_newest = true;
  }
}

void FeatureMap::selectCandidates(int min_track_length, int max_track_length,
                                  std::vector<UpdateCandidate>* out) const {
  out->clear();
  std::vector<std::pair<int, UpdateCandidate>> sel;
  for (const auto& kv : tracks_) {
    const FeatureTrack& t = kv.second;
    const int n = static_cast<int>(t.clone_ids.size());
    UpdateCandidate c;
    c.id = t.id;
    // Priority: lost tracks first (their information is gone if not used now), then tracks at
    // max length (deferrable: if the update is capped they are retried at the next frame); each
    // group longest first.
    if (!t.seen_in_newest) {
      c.lost = true;
      sel.emplace_back(n + 100000, c);  // erased in finish() even if too short
    } else if (n >= max_track_length && n - 1 >= min_track_length) {
      sel.emplace_back(n - 1, c);
    }
  }
  std::sort(sel.begin(), sel.end(), [](const std::pair<int, UpdateCandidate>& a,
                                       const std::pair<int, UpdateCandidate>& b) {
    return a.first != b.first ? a.first > b.first : a.second.id < b.second.id;
  });
  for (const auto& s : sel) out->push_back(s.second);
}

void FeatureMap::finish(const UpdateCandidate& c, bool used) {
  auto it = tracks_.find(c.id);
  if (it == tracks_.end()) return;
  if (c.lost) {
    tracks_.erase(it);
    return;
  }
  if (used) {
    FeatureTrack& t = it->second;
    t.clone_ids.erase(t.clone_ids.begin(), t.clone_ids.end() - 1);
    t.uv.erase(t.uv.begin(), t.uv.end() - 1);
    t.px.erase(t.px.begin(), t.px.end() - 1);
  }
}

void FeatureMap::removeClone(std::uint64_t clone_id) {
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    FeatureTrack& t = it->second;
    auto pos = std::find(t.clone_ids.begin(), t.clone_ids.end(), clone_id);
    if (pos != t.clone_ids.end()) {
      t.uv.erase(t.uv.begin() + (pos - t.clone_ids.begin()));
      t.px.erase(t.px.begin() + (pos - t.clone_ids.begin()));
      t.clone_ids.erase(pos);
    }
    if (t.clone_ids.empty()) it = tracks_.erase(it); else ++it;
  }
}

const FeatureTrack* FeatureMap::find(std::uint64_t id) const {
  auto it = tracks_.find(id);
  return it == tracks_.end() ? nullptr : &it->second;
}

int selectCloneToRemove(const FilterState& s, const WindowOptions& opt) {
  const int n = static_cast<int>(s.clones.size());
  if (n <= opt.max_clones) return -1;
  if (opt.pruning == PruningPolicy::kKeyframe && n >= 3) {
    const Clone& a = s.clones[n - 3];
    const Clone& b = s.clones[n - 2];
    const double dp = (b.p_b_in_w - a.p_b_in_w).norm();
    const double dr = angleBetween(a.q_w_b, b.q_w_b);
    if (dp < opt.keyframe_min_translation_m && dr < opt.keyframe_min_rotation_rad) return n - 2;
  }
  return 0;
}

}  // namespace mono_msckf
