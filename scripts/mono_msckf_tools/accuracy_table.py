"""Accuracy and timing tables: runs the offline runner on simulated EuRoC-format sequences, scores
each run with evaluate (ATE, SE(3) alignment) and nees, and prints Markdown tables.

  accuracy_table [--data data/sim] [--out out/accuracy] [--sequences A B ...]
  accuracy_table --gate-study data/gate   # ORB gate on vs off over every seed found there
"""
import argparse
import csv
import json
import os
import re
import statistics
import subprocess
import sys

from . import nees as nees_mod
from .evaluate import evaluate

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_SEQUENCES = ["V1_02_medium", "V1_03_difficult", "V2_01_easy", "MH_04_difficult"]
PAPER_TABLE4 = {"V1_02_medium": 0.089, "V1_03_difficult": 0.134, "V2_01_easy": 0.097, "MH_04_difficult": 0.394}


def run_sequence(seq_dir, out_dir, config, overrides=()):
    """overrides: "section/key=value" strings, passed as --set (e.g. the gate-off baseline)."""
    os.makedirs(out_dir, exist_ok=True)
    cmd = [os.path.join(ROOT, "scripts", "offline"), "--input", seq_dir, "--out", out_dir, "--config", config,
           "--quiet"]
    for o in overrides:
        cmd += ["--set", o]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"offline failed on {seq_dir}:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
    m = re.findall(r"REALTIME_FACTOR=([0-9.]+)", proc.stdout)
    gt = os.path.join(seq_dir, "mav0", "state_groundtruth_estimate0", "data.csv")
    res, _ = evaluate(os.path.join(out_dir, "trajectory.tum"), gt, "se3")
    row = {"ate_m": res["ate_pos_m"]["rmse"], "drift_pct": res["rpe_drift_pct"],
           "path_m": res["path_length_m"], "rt": float(m[-1]) if m else float("nan")}
    cov = os.path.join(out_dir, "covariance.csv")
    if os.path.exists(cov):
        n = nees_mod.compute_nees(os.path.join(out_dir, "trajectory.tum"), cov, gt)
        row["nees_rot"], row["nees_pos"] = n["nees_orientation"], n["nees_position"]
    row.update(timing_stats(os.path.join(out_dir, "timing.csv")))
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(row, f, indent=2)
    return row


def timing_stats(path):
    cols = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            if r.get("initialized", "1") != "1":
                continue
            for k, v in r.items():
                if k.endswith("_ms"):
                    cols.setdefault(k, []).append(float(v))
    out = {}
    for k, v in cols.items():
        v = sorted(v)
        out[k + "_median"] = statistics.median(v)
        out[k + "_p95"] = v[min(len(v) - 1, int(0.95 * (len(v) - 1) + 0.5))]
    return out


def fmt(x, f="{:.3f}"):
    return "–" if x is None or x != x else f.format(x)


def main(argv=None):
    p = argparse.ArgumentParser(prog="accuracy_table", description=__doc__.split("\n")[0])
    p.add_argument("--data", default=os.path.join(ROOT, "data", "sim"))
    p.add_argument("--out", default=os.path.join(ROOT, "out", "accuracy"))
    p.add_argument("--config", default=os.path.join(ROOT, "config", "euroc.yaml"))
    p.add_argument("--sequences", nargs="*", default=DEFAULT_SEQUENCES)
    p.add_argument("--gate-study", default=None, help="folder of NAME_sSEED sequences: gate on vs off")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)

    if args.gate_study:
        return gate_study(args)
    rows = {}
    for s in args.sequences:
        d = os.path.join(args.data, s)
        if not os.path.isdir(d):
            print(f"accuracy_table: {d} missing (scripts/make_test_data.sh makes it)", file=sys.stderr)
            return 2
        rows[s] = run_sequence(d, os.path.join(args.out, s), args.config)
        print(f"{s}: ATE {rows[s]['ate_m']:.4f} m", file=sys.stderr)
    print("| sequence | path [m] | ATE RMSE [m] (SE(3)) | drift [% of distance] | NEES orientation | NEES position "
          "| paper, real EuRoC [m] |")
    print("|---|---|---|---|---|---|---|")
    for s, r in rows.items():
        print(f"| {s} | {r['path_m']:.1f} | {r['ate_m']:.3f} | {fmt(r['drift_pct'], '{:.2f}')} | "
              f"{fmt(r.get('nees_rot'), '{:.2f}')} | {fmt(r.get('nees_pos'), '{:.2f}')} | {PAPER_TABLE4.get(s, '–')} |")
    print()
    print("| sequence | front-end median / p95 [ms] | back-end median / p95 [ms] | real-time factor |")
    print("|---|---|---|---|")
    for s, r in rows.items():
        print(f"| {s} | {r['frontend_ms_median']:.2f} / {r['frontend_ms_p95']:.2f} | "
              f"{r['backend_ms_median']:.2f} / {r['backend_ms_p95']:.2f} | {r['rt']:.2f}x |")
    return 0


def gate_study(args):
    seqs = sorted(d for d in os.listdir(args.gate_study) if os.path.isdir(os.path.join(args.gate_study, d)))
    res = {}
    for d in seqs:
        m = re.match(r"(.+)_s(\d+)$", d)
        if not m:
            continue
        name = m.group(1)
        for label, overrides in (("on", ()), ("off", ("frontend/orb_gate/enabled=false",))):
            r = run_sequence(os.path.join(args.gate_study, d), os.path.join(args.out, "gate", label, d), args.config,
                             overrides)
            res.setdefault(name, {}).setdefault(label, []).append(r["ate_m"])
            print(f"{d} gate {label}: ATE {r['ate_m']:.4f} m", file=sys.stderr)
    print("| sequence (seeds) | ORB gate on: ATE mean / std [m] | ORB gate off: ATE mean / std [m] |")
    print("|---|---|---|")
    for name, r in res.items():
        on, off = r.get("on", []), r.get("off", [])
        sd = lambda v: statistics.stdev(v) if len(v) > 1 else float("nan")
        print(f"| {name} ({len(on)}) | {statistics.mean(on):.3f} / {fmt(sd(on))} | "
              f"{statistics.mean(off):.3f} / {fmt(sd(off))} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
