#!/usr/bin/env bash
# Online calibration benchmark (issue 13): the four shared EuRoC motions x 3 seeds, 3 s still + 60 s,
# rendered twice by scripts/simulate (exact calibration, and --calib-error: focal lengths +0.5 % /
# -0.375 %, principal point (1.2, -0.8) px, camera 0.3 deg / 5 mm off), each run through
# scripts/offline with the intrinsics estimated and fixed. The calib render is also run given the
# calibration it was rendered with (kind "true": a folder of links whose cam0/sensor.yaml is the
# render's sensor_true.yaml): the same images with and without the error, so the ratio
# error / true measures the calibration error alone, free of the difference between two renders.
# Prints one row per run (ATE, the intrinsics error against the truth in simulation.json, the
# back-end median) and the means.
#   scripts/calibration_benchmark.sh RENDER_DIR OUT_DIR [CONFIG]
# MOTIONS and SEEDS (environment) narrow the set, DURATION (s, default 60) sets the flight length. Renders already in RENDER_DIR (<motion>_s<seed>_exact, <motion>_s<seed>_calib) are reused; the <motion>_s<seed>_true folders of links are made there.
set -uo pipefail
ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
R=${1:?render dir}; OUT=${2:?out dir}; CFG=${3:-$ROOT/config/euroc.yaml}
PY="${MONO_MSCKF_VENV:-$ROOT/.venv}/bin/python"
export PATH=/usr/bin:$PATH PYTHONPATH="$ROOT/scripts${PYTHONPATH:+:$PYTHONPATH}"
mkdir -p "$R" "$OUT"
R="$(cd "$R" && pwd)"  # absolute: the true-calibration folders link into it
rows="$OUT/results.tsv"
printf 'folder\tintrinsics\tate_m\tfx_err_pct\tfy_err_pct\tcx_err_px\tcy_err_px\tbackend_median_ms\n' > "$rows"
for m in ${MOTIONS:-V1_02_medium V1_03_difficult MH_04_difficult V2_01_easy}; do for s in ${SEEDS:-1 2 3}; do for kind in exact calib true; do
  d="$R/${m}_s${s}_$kind"
  extra=(); [ "$kind" = calib ] && extra=(--calib-error)
  if [ "$kind" = true ]; then
    # The calib render's images, IMU and ground truth, with the calibration they were rendered with.
    c="$R/${m}_s${s}_calib"
    [ -f "$c/mav0/cam0/sensor_true.yaml" ] || { echo "no true calibration in $c: skipped" >&2; continue; }
    mkdir -p "$d/mav0/cam0"
    for x in "$c"/mav0/*; do [ "$(basename "$x")" = cam0 ] || ln -sfn "$x" "$d/mav0/$(basename "$x")"; done
    ln -sfn "$c/mav0/cam0/data" "$d/mav0/cam0/data"
    ln -sfn "$c/mav0/cam0/data.csv" "$d/mav0/cam0/data.csv"
    ln -sfn "$c/simulation.json" "$d/simulation.json"
    cp "$c/mav0/cam0/sensor_true.yaml" "$d/mav0/cam0/sensor.yaml"
  fi
  [ -f "$d/simulation.json" ] || "$ROOT/scripts/simulate" --trajectory "${MONO_MSCKF_SHARED_DATA_DIR:-$ROOT/../shared/data}/euroc_groundtruth/$m.csv" \
      --duration "${DURATION:-60}" --still 3 --seed "$s" "${extra[@]}" --no-bag --no-progress --out "$d" > "$d.simulate.log" 2>&1 \
      || { echo "render failed: $d (see $d.simulate.log)" >&2; continue; }
  for intr in estimated fixed; do
    set_intr=(); [ "$intr" = fixed ] && set_intr=(--set estimator/estimate_intrinsics=false)
    o="$OUT/${m}_s${s}_${kind}_$intr"; mkdir -p "$o"
    "$ROOT/scripts/offline" --input "$d" --out "$o" --config "$CFG" "${set_intr[@]}" --quiet > "$o/offline.log" 2>&1
    ate=$("$PY" -m mono_msckf_tools.evaluate --est "$o/trajectory.tum" --gt "$d/mav0/state_groundtruth_estimate0/data.csv" 2>&1 \
          | sed -n 's/^ATE_RMSE_M=//p' | tail -1)
    errs=$("$PY" - "$d/simulation.json" "$o/offline.log" <<'EOF'
import json, re, sys
sim = json.load(open(sys.argv[1]))
cal = sim.get("camera_calibration_error")
true = cal["true"]["intrinsics"] if cal else None
log = open(sys.argv[2]).read()
m = re.search(r"^intrinsics: fx ([-\d.]+) fy ([-\d.]+) cx ([-\d.]+) cy ([-\d.]+)", log, re.M)
be = re.search(r"backend ms/frame: median ([\d.]+)", log)
if true is None:  # exact render: the truth is its own sensor.yaml
    s = re.search(r"intrinsics: \[([^\]]+)\]", open(sys.argv[1].replace("simulation.json", "mav0/cam0/sensor.yaml")).read())
    true = [float(v) for v in s.group(1).split(",")]
if m:
    est = [float(v) for v in m.groups()]
    out = [100 * (est[0] / true[0] - 1), 100 * (est[1] / true[1] - 1), est[2] - true[2], est[3] - true[3]]
    print("\t".join("%.4f" % v for v in out), end="")
else:
    print("\t".join(["-"] * 4), end="")
print("\t" + (be.group(1) if be else "-"))
EOF
)
    printf '%s\t%s\t%s\t%s\n' "${m}_s${s}_$kind" "$intr" "${ate:-nan}" "$errs" | tee -a "$rows"
  done
done; done; done
"$PY" - "$rows" <<'EOF'
import collections, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])][1:]
acc = collections.defaultdict(list)
for r in rows:
    motion = r[0].rsplit("_s", 1)[0]
    kind = r[0].rsplit("_", 1)[1]
    acc[(motion, kind, r[1])].append(float(r[2]))
print("\nmean ATE [m] over the seeds (calibration error / exact render; error / the same images given their true calibration):")
for motion in sorted({k[0] for k in acc}):
    e = {k[1:]: sum(v) / len(v) for k, v in acc.items() if k[0] == motion}
    line = "  %-16s exact: estimated %.4f fixed %.4f | error: estimated %.4f (%.2fx) fixed %.4f (%.2fx)" % (
        motion, e[("exact", "estimated")], e[("exact", "fixed")], e[("calib", "estimated")],
        e[("calib", "estimated")] / e[("exact", "estimated")], e[("calib", "fixed")],
        e[("calib", "fixed")] / e[("exact", "estimated")])
    if ("true", "estimated") in e:
        line += " | true calibration: estimated %.4f (error %.2fx)" % (
            e[("true", "estimated")], e[("calib", "estimated")] / e[("true", "estimated")])
    print(line)
EOF
