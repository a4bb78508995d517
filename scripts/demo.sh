#!/usr/bin/env bash
# The main job on an embedded default, end to end: set up if needed, simulate a short EuRoC-like
# sequence (20 s of V2_01_easy's motion after 3 s standing still; the built-in figure8 when the
# shared EuRoC ground truths are absent), run mono_msckf on it (offline runner), print the ATE and
# timing, and write the plots. With --rviz the bag is also played through launch/euroc.launch with
# rviz open (needs a display), so you watch the same run live.
# Usage: scripts/demo.sh [--rviz] [--out DIR] [--duration S] [--seed N] [--trajectory NAME_OR_CSV]
set -euo pipefail
source "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/common.sh"

rviz=0; out="$MONO_MSCKF_ROOT/out/demo"; duration=20; seed=1; traj=""
while [ $# -gt 0 ]; do
  case "$1" in
    --rviz) rviz=1 ;;
    --out) out="$2"; shift ;;
    --duration) duration="$2"; shift ;;
    --seed) seed="$2"; shift ;;
    --trajectory) traj="$2"; shift ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    *) log "unknown option $1"; exit 2 ;;
  esac
  shift
done
if [ -z "$traj" ]; then
  traj="$(readlink -f "${MONO_MSCKF_SHARED_DATA_DIR:-$MONO_MSCKF_ROOT/../shared/data}/euroc_groundtruth/V2_01_easy.csv" 2>/dev/null || true)"
  [ -f "$traj" ] || traj=figure8
fi

# 1. Set-up (idempotent; skipped when the build and the venv exist).
if [ ! -x "$MONO_MSCKF_WS/devel/lib/mono_msckf/offline" ] || [ ! -x "$MONO_MSCKF_VENV/bin/python" ]; then
  log "first run: scripts/setup.sh (system packages, Python venv, build)"
  "$MONO_MSCKF_ROOT/scripts/setup.sh"
fi
source_ros_ws

# 2. Simulate (cached per trajectory/duration/seed).
name="$(basename "$traj" .csv)_${duration}s_seed${seed}"
sim="$out/sim_$name"
if [ ! -f "$sim/data.bag" ] || [ ! -f "$sim/simulation.json" ]; then
  log "simulating $name into $sim"
  "$MONO_MSCKF_ROOT/scripts/simulate" --trajectory "$traj" --out "$sim" --duration "$duration" --seed "$seed"
else
  log "using the cached simulation $sim"
fi
gt="$sim/mav0/state_groundtruth_estimate0/data.csv"

# 3. Optional live run through the nodelets with rviz (same algorithm as the offline runner).
if [ "$rviz" = 1 ]; then
  export ROS_MASTER_URI="http://127.0.0.1:${MONO_MSCKF_ROS_PORT:-11511}" ROS_HOSTNAME=127.0.0.1
  pids=()
  cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; }
  trap cleanup EXIT
  roscore -p "${ROS_MASTER_URI##*:}" >/dev/null 2>&1 & pids+=($!)
  sleep 3
  roslaunch "$MONO_MSCKF_ROOT/launch/euroc.launch" use_sim_time:=true rviz:=true output:=log & pids+=($!)
  sleep 6
  log "playing the bag through euroc.launch (rviz shows path, odometry, tf, points, tracking image)"
  rosbag play --clock -q --queue=1000 --delay=2 "$sim/data.bag"
  log "live run done; close rviz or press Ctrl-C to finish"
fi

# 4. Offline runner, 5. accuracy and plots.
run="$out/run_$name"
"$MONO_MSCKF_ROOT/scripts/offline" --input "$sim" --out "$run" --quiet | tee "$run.log"
"$MONO_MSCKF_ROOT/scripts/evaluate" --est "$run/trajectory.tum" --gt "$gt" --align se3 \
  --plots "$out/plots_$name" --json "$out/ate_$name.json" | tee "$run.eval"
echo
echo "==== demo summary ($name) ===="
grep -E "frontend ms/frame|REALTIME_FACTOR" "$run.log"
grep -E "^ATE position|^ATE_RMSE_M" "$run.eval"
echo "trajectory: $run/trajectory.tum   timing: $run/timing.csv   plots: $out/plots_$name/"
