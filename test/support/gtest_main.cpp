// main() of every core gtest binary. When tests were skipped (GTEST_SKIP: shared data missing
// outside CI) and none failed, it prints a marker line that ctest's SKIP_REGULAR_EXPRESSION
// (CMakeLists.txt) matches, so ctest counts the binary as skipped. ctest's skip expression wins
// over the exit code, so matching gtest's own "[  SKIPPED ]" would hide a failure in the same
// binary as a skip; this marker is printed only when nothing failed.
#include <cstdio>

#include <gtest/gtest.h>

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  const int skipped = testing::UnitTest::GetInstance()->skipped_test_count();
  if (rc == 0 && skipped > 0) std::printf("MONO_MSCKF_SKIPPED_NO_FAILURE: %d test(s) skipped\n", skipped);
  return rc;
}
