// Tiny timing helpers shared by the benchmarks: per-sample wall times and their median / p95.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

namespace mono_msckf {
namespace bench {

inline double nowUs() {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(q * (v.size() - 1) + 0.5);
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

inline void printRow(const std::string& name, const std::vector<double>& samples, const char* unit) {
  std::printf("%-40s median %9.3f %s   p95 %9.3f %s   (n=%zu)\n", name.c_str(), percentile(samples, 0.5), unit,
              percentile(samples, 0.95), unit, samples.size());
}

}  // namespace bench
}  // namespace mono_msckf
