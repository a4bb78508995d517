#!/usr/bin/env bash
# Screenshot of rviz (committed config rviz/mono_msckf.rviz) while a bag plays through euroc.launch,
# under a virtual display (xvfb): scripts/rviz_screenshot.sh BAG OUT.png [SECONDS_INTO_PLAY]
# Starts its own roscore on a private port; stops everything it started.
set -euo pipefail
source "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/common.sh"
bag="${1:?usage: rviz_screenshot.sh BAG OUT.png [SECONDS]}"
out="$(readlink -f "${2:?usage: rviz_screenshot.sh BAG OUT.png [SECONDS]}")"
shot_at="${3:-0}"
source_ros_ws
if [ "${_MONO_MSCKF_IN_XVFB:-0}" != 1 ]; then
  export _MONO_MSCKF_IN_XVFB=1
  exec xvfb-run -a -s "-screen 0 1400x900x24" "$0" "$@"
fi
export ROS_MASTER_URI="http://127.0.0.1:${MONO_MSCKF_ROS_PORT:-11599}" ROS_HOSTNAME=127.0.0.1
pids=()
cleanup() { for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done; sleep 2;
            for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
roscore -p "${ROS_MASTER_URI##*:}" >/dev/null 2>&1 & pids+=($!)
sleep 3
roslaunch "$MONO_MSCKF_ROOT/launch/euroc.launch" use_sim_time:=true rviz:=true output:=log >/dev/null 2>&1 & pids+=($!)
sleep 8
play_s="$(rosbag info -y -k duration "$bag" | cut -d. -f1)"
[ "$shot_at" = 0 ] && shot_at=$((play_s - 1))
log "playing $bag (${play_s} s); screenshot at ${shot_at} s"
rosbag play --clock -q --queue=1000 "$bag" >/dev/null 2>&1 & play_pid=$!; pids+=($play_pid)
sleep "$shot_at"
import -window root "$out"
log "screenshot written to $out"
wait "$play_pid" || true
