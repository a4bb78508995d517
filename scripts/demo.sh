#!/usr/bin/env bash
# Interim demo (until the nodelets land): set up, then show the IMU core at work —
# 60 s of propagation against an analytic trajectory and the per-step benchmark.
set -euo pipefail
source "$(dirname "$0")/common.sh"
"$MONO_MSCKF_ROOT/scripts/setup.sh"
tests_dir="$MONO_MSCKF_PKG_BUILD/tests"
"$tests_dir/test_imu_propagation" --gtest_filter='*Reproduces*:*Numerical*' | grep figure
"$MONO_MSCKF_ROOT/scripts/benchmark.sh" --no-build bench_imu
