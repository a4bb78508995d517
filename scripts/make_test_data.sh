#!/usr/bin/env bash
# Generates the standard simulated test set (EuRoC ASL folders + data.bag) under the git-ignored
# data/ folder: a short CI sequence and the four sequences that replay the real EuRoC ground
# truths of ../shared/data/euroc_groundtruth (for the accuracy table).
#   data/sim/ci_figure8        figure-eight, 3 s still + 25 s motion (CI, <= 30 s)
#   data/sim/V1_02_medium      \
#   data/sim/V1_03_difficult    |  3 s still + the whole real flight, EuRoC cam0 + ADIS16448
#   data/sim/V2_01_easy         |  (rooms for V*, a hall for MH_*)
#   data/sim/MH_04_difficult   /
# A sequence that is already complete (simulation.json present) is skipped unless --force.
# Usage: scripts/make_test_data.sh [--out DIR] [--only NAME] [--force] [--ci-only]
set -euo pipefail
ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
OUT="$ROOT/data/sim"
SHARED="${MONO_MSCKF_SHARED_DATA_DIR:-$ROOT/../shared/data}"
only=""; force=0; ci_only=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --force) force=1; shift ;;
    --ci-only) ci_only=1; shift ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    *) echo "make_test_data.sh: unknown option $1" >&2; exit 2 ;;
  esac
done

# name | trajectory | extra simulate options (fixed seeds: the set is reproducible)
SEQUENCES=(
  "ci_figure8|figure8|--duration 25 --seed 1"
  "V1_02_medium|$SHARED/euroc_groundtruth/V1_02_medium.csv|--seed 2"
  "V1_03_difficult|$SHARED/euroc_groundtruth/V1_03_difficult.csv|--seed 3"
  "V2_01_easy|$SHARED/euroc_groundtruth/V2_01_easy.csv|--seed 4"
  "MH_04_difficult|$SHARED/euroc_groundtruth/MH_04_difficult.csv|--seed 5"
)

start=$(date +%s)
mkdir -p "$OUT"
for entry in "${SEQUENCES[@]}"; do
  IFS='|' read -r name traj opts <<<"$entry"
  [ -n "$only" ] && [ "$only" != "$name" ] && continue
  [ "$ci_only" = 1 ] && [ "$name" != ci_figure8 ] && continue
  dir="$OUT/$name"
  if [ "$force" = 0 ] && [ -f "$dir/simulation.json" ] && [ -f "$dir/data.bag" ]; then
    echo "[make_test_data] $name: already there ($dir), skipped (--force to redo)"
    continue
  fi
  rm -rf "$dir"
  t0=$(date +%s)
  echo "[make_test_data] $name: simulating from $traj"
  # shellcheck disable=SC2086
  "$ROOT/scripts/simulate" --trajectory "$traj" --out "$dir" --still 3 $opts
  echo "[make_test_data] $name: done in $(( $(date +%s) - t0 )) s"
done
echo "[make_test_data] test set in $OUT ($(du -sh "$OUT" | cut -f1)), total $(( $(date +%s) - start )) s"
