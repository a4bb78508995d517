#!/usr/bin/env bash
# Builds (if needed) and runs every benchmark in bench/: each prints median and p95 per stage.
# Usage: scripts/benchmark.sh [--no-build] [NAME...]   e.g. scripts/benchmark.sh bench_imu
set -euo pipefail
source "$(dirname "$0")/common.sh"
build=1
names=()
for arg in "$@"; do
  case "$arg" in
    --no-build) build=0 ;;
    *) names+=("$arg") ;;
  esac
done
[ "$build" = 1 ] && "$MONO_MSCKF_ROOT/scripts/setup.sh" --no-venv
bench_dir="$MONO_MSCKF_WS/build/mono_msckf/bench"
[ "${#names[@]}" -gt 0 ] || names=($(ls "$bench_dir"))
log "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for n in "${names[@]}"; do
  log "== $n"
  (cd "$MONO_MSCKF_ROOT" && "$bench_dir/$n")
done
