// Dumps ORB Hamming distances of true and wrong feature pairs on the real EuRoC frames to CSV (one
// "set,distance" row per pair), for scripts/orb_histograms.py (paper Figures 2/3).
// Sets: warp_true (known rotation warps, KLT within 0.5 px of the truth), klt_true (adjacent real
// frames, KLT + forward-backward), reversed (a true list in reversed order), shifted (5-30 px).
// Usage: bench_orb_hist out.csv [frame_pairs=40] [warps=20] [steer=0]
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "support/frontend_orb_pairs.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s out.csv [frame_pairs=40] [warps=20] [steer=0]\n", argv[0]);
    return 2;
  }
  const int frame_pairs = argc > 2 ? std::atoi(argv[2]) : 40;
  const int warps = argc > 3 ? std::atoi(argv[3]) : 20;
  const bool steer = argc > 4 && std::atoi(argv[4]) != 0;
  const mono_msckf::test::OrbPairSets s = mono_msckf::test::collectOrbPairs(frame_pairs, warps, 2024, steer);
  if (s.warp_true.empty() || s.klt_true.empty()) {
    std::fprintf(stderr, "no pairs: are the EuRoC frames under ../shared/data?\n");
    return 1;
  }
  std::ofstream out(argv[1]);
  if (!out) {
    std::fprintf(stderr, "cannot write %s\n", argv[1]);
    return 1;
  }
  out << "set,distance\n";
  auto dump = [&](const char* name, const std::vector<int>& v) {
    for (int d : v) out << name << ',' << d << '\n';
  };
  dump("warp_true", s.warp_true);
  dump("klt_true", s.klt_true);
  dump("reversed", s.reversed);
  dump("shifted", s.shifted);
  std::printf("wrote %zu + %zu true and %zu + %zu wrong pairs to %s (orientation: %s)\n", s.warp_true.size(),
              s.klt_true.size(), s.reversed.size(), s.shifted.size(), argv[1], steer ? "intensity centroid" : "none");
  return 0;
}
