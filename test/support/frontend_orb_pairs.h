// Pairs of ORB descriptors for the gate experiments (paper section 5, Figures 2/3): true pairs from
// known rotation warps and from KLT tracks between adjacent real EuRoC frames, wrong pairs from the
// reversed order of a true list and from random 5-30 px shifts. Shared by test_orb_gate and the
// bench_orb_hist tool.
#pragma once

#include <string>
#include <vector>

#include "mono_msckf/core/frontend/orb_gate.h"

namespace mono_msckf {
namespace test {

struct OrbPairSets {
  std::vector<int> warp_true;      // known rotation warps (0.5-3 deg), KLT within 0.5 px of the truth
  std::vector<int> klt_true;       // adjacent real frames, KLT + forward-backward
  std::vector<int> reversed;       // a true list matched in reversed order
  std::vector<int> shifted;        // the current point moved by 5-30 px in a random direction
  std::vector<double> shift_px;    // the shift of each `shifted` pair
};

// frame_pairs: how many adjacent real frame pairs; warps: how many warped images.
OrbPairSets collectOrbPairs(int frame_pairs, int warps, unsigned seed, bool steer);

struct DistanceStats {
  double mode = 0.0;     // peak of the histogram (1-wide bins smoothed over 5)
  double mean = 0.0;
  double stddev = 0.0;
  std::size_t n = 0;
};
DistanceStats distanceStats(const std::vector<int>& d);

}  // namespace test
}  // namespace mono_msckf
