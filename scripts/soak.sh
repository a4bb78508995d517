#!/usr/bin/env bash
# Soak test (not in CI): a bag played in a loop at 5x through euroc.launch (both nodelets in one
# manager) for 20 minutes. Samples the manager's resident memory every 5 s (printed each minute)
# and fits its slope after a warm-up to the minute means and peaks (target: flat, within 5 % over
# the run); from /diagnostics it prints the IMU samples and frames dropped (target 0), the
# divergences (target 0) and the resets (one per loop is expected: each loop is a time jump back,
# which the nodelets answer with a reset).
# Usage: scripts/soak.sh [--minutes M] [--rate R] [--bag BAG] [--warmup-minutes W]
#   default bag: the simulated rostest sequence (build/test_data, rendered if missing).
set -uo pipefail
source "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/common.sh"

minutes=20; rate=5; bag=""; warmup=3
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --bag) bag="$2"; shift 2 ;;
    --warmup-minutes) warmup="$2"; shift 2 ;;
    -h|--help) sed -n 2,9p "$0"; exit 0 ;;
    *) log "soak: unknown option $1"; exit 2 ;;
  esac
done
[ -f "$MONO_MSCKF_WS/devel/setup.bash" ] || { log "soak: not built; run scripts/setup.sh first"; exit 2; }
source_ros_ws
if [ -z "$bag" ]; then
  seq=$(cd "$MONO_MSCKF_ROOT/test/ros" && /usr/bin/python3 -c \
        'import rostest_support as rs; print(rs.ensure_sim_sequence(lambda m: None))' | tail -1) || exit 1
  # (the renderer prints its progress on stdout too when it has to render: the path is the last line)
  bag="$seq/data.bag"
fi
[ -f "$bag" ] || { log "soak: no bag $bag"; exit 2; }

out="$MONO_MSCKF_BUILD/soak"
mkdir -p "$out"
export ROS_MASTER_URI="http://localhost:${SOAK_ROS_PORT:-11411}"
export ROS_LOG_DIR="$out/ros_log"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null; done
  sleep 3
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done
}
trap cleanup EXIT

roscore -p "${SOAK_ROS_PORT:-11411}" > "$out/roscore.log" 2>&1 & pids+=($!)
sleep 4
roslaunch mono_msckf euroc.launch output:=log > "$out/launch.log" 2>&1 & pids+=($!)
sleep 6
manager=$(pgrep -f "__name:=mono_msckf_manager" | head -1)
[ -n "$manager" ] || { log "soak: the nodelet manager did not start (see $out/launch.log)"; exit 1; }
/usr/bin/python3 "$MONO_MSCKF_ROOT/scripts/soak_diagnostics.py" > "$out/diagnostics.txt" 2>&1 & pids+=($!)
rosbag play --loop --quiet --queue=1000 -r "$rate" "$bag" > "$out/play.log" 2>&1 & pids+=($!)

log "soak: $minutes min of $bag looped at ${rate}x; manager pid $manager"
# RSS every 5 s: it saw-tooths with the bag loops (one reset per loop), so one sample a minute reads
# wherever in the tooth it lands; the per-minute mean and peak are what the slope is fitted to.
rss_file="$out/rss.csv"
echo "second,rss_kb" > "$rss_file"
for ((t = 0; t <= minutes * 60; t += 5)); do
  rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$manager/status" 2>/dev/null)
  [ -n "$rss" ] || { log "soak: the nodelet manager is gone at second $t"; exit 1; }
  echo "$t,$rss" >> "$rss_file"
  if [ $((t % 60)) = 0 ]; then
    printf 'minute %3d  RSS %8.1f MB\n' "$((t / 60))" "$(echo "$rss / 1024" | bc -l)"
  fi
  [ "$t" -lt $((minutes * 60)) ] && sleep 5
done

/usr/bin/python3 - "$rss_file" "$warmup" "$out/diagnostics.txt" <<'PY'
import collections, csv, sys
per_min = collections.defaultdict(list)
for r in csv.DictReader(open(sys.argv[1])):
    per_min[min(int(r["second"]) // 60, 10**9)].append(float(r["rss_kb"]) / 1024.0)
last_min = max(per_min)
if len(per_min[last_min]) == 1 and last_min > 0:  # the final sample opens a minute of its own
    per_min[last_min - 1] += per_min.pop(last_min)
warmup = int(sys.argv[2])
minutes = sorted(m for m in per_min if m >= warmup)


def fit(values):
    n = len(values)
    mx = sum(m for m, _ in values) / n
    my = sum(v for _, v in values) / n
    den = sum((m - mx) ** 2 for m, _ in values) or 1.0
    slope = sum((m - mx) * (v - my) for m, v in values) / den
    span = values[-1][0] - values[0][0]
    return slope, (100.0 * slope * span / my if my else 0.0), span


if not minutes:
    print("RSS: no full minute after the %d-minute warm-up" % warmup)
else:
    means = [(m, sum(per_min[m]) / len(per_min[m])) for m in minutes]
    peaks = [(m, max(per_min[m])) for m in minutes]
    s_mean, g_mean, span = fit(means)
    s_peak, g_peak, _ = fit(peaks)
    print("RSS after warm-up (minutes %d-%d, %d samples): minute means %.1f -> %.1f MB, peaks %.1f -> %.1f MB"
          % (minutes[0], minutes[-1], sum(len(per_min[m]) for m in minutes), means[0][1], means[-1][1], peaks[0][1], peaks[-1][1]))
    print("RSS slope: minute means %.3f MB/min = %.1f %% over %d min; minute peaks %.3f MB/min = %.1f %% "
          "(target within 5 %%)" % (s_mean, g_mean, span, s_peak, g_peak))
last = {}
for line in open(sys.argv[3]):
    if line.startswith("DIAG "):
        last = dict(kv.split("=", 1) for kv in line[5:].strip().split("\t") if "=" in kv)
keys = ["imu samples", "imu dropped", "imu inbox overflow", "frames in", "frames dropped", "frames missing upstream",
        "resets", "divergences", "imu timeline restarts"]
print("diagnostics at the end: " + ", ".join("%s %s" % (k, last.get(k, "?")) for k in keys))
PY
