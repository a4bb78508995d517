#!/usr/bin/env bash
# Builds the package in a catkin workspace under build/.ws (git-ignored; MONO_MSCKF_WS chooses another):
# core library, nodelets, offline runner, tests and benchmarks. Extra arguments go to catkin_make
# (e.g. -DMONO_MSCKF_TSAN=ON; scripts/test.sh --sanitize builds that way in its own workspace).
set -euo pipefail
source "$(dirname "$0")/common.sh"
mkdir -p "$MONO_MSCKF_WS/src" "$MONO_MSCKF_LOGS"
ln -sfn "$MONO_MSCKF_ROOT" "$MONO_MSCKF_WS/src/mono_msckf"
cd "$MONO_MSCKF_WS"
jobs="${MONO_MSCKF_JOBS:-$(nproc)}"
log "building in $MONO_MSCKF_WS ($jobs jobs)"
catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCMAKE_BUILD_TYPE=Release "$@" -j"$jobs" \
  > "$MONO_MSCKF_LOGS/build.log" 2>&1 || { tail -n 60 "$MONO_MSCKF_LOGS/build.log"; log "build FAILED (full log: $MONO_MSCKF_LOGS/build.log)"; exit 1; }
log "build ok"
