// Where the tests find ../shared/data, and what a test does when it is missing: outside CI it is
// skipped (GTEST_SKIP, reported by ctest as skipped), under CI=true it FAILS, so that a CI run
// without its data cannot pass by skipping.
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mono_msckf {
namespace test {

// $MONO_MSCKF_SHARED_DATA_DIR when set (as for pytest), else ../shared/data next to the source tree.
std::string sharedDataDir();
// True when the environment variable CI is "true" (set by CI services and by .ci/run's callers).
bool runningInCi();
// Files (relative to sharedDataDir()) the real-EuRoC tests read.
const std::vector<std::string>& eurocV101Files();
// Empty when every relative path exists (and is readable) under sharedDataDir(); else what is missing.
std::string missingSharedData(const std::vector<std::string>& rel_paths);

}  // namespace test
}  // namespace mono_msckf

// First statement of a TEST body that reads shared data (GTEST_SKIP / FAIL return from it).
#define MONO_MSCKF_REQUIRE_SHARED_DATA(rel_paths)                                                   \
  do {                                                                                              \
    const std::string mono_msckf_missing_ = ::mono_msckf::test::missingSharedData(rel_paths);       \
    if (!mono_msckf_missing_.empty()) {                                                             \
      if (::mono_msckf::test::runningInCi()) {                                                      \
        FAIL() << mono_msckf_missing_ << " (CI=true: missing test data is a failure, not a skip)";  \
      } else {                                                                                      \
        GTEST_SKIP() << mono_msckf_missing_;                                                        \
      }                                                                                             \
    }                                                                                               \
  } while (0)

// The real EuRoC V1_01 start (frames, IMU, sensor files).
#define MONO_MSCKF_REQUIRE_EUROC_DATA() MONO_MSCKF_REQUIRE_SHARED_DATA(::mono_msckf::test::eurocV101Files())
