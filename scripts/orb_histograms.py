#!/usr/bin/env python3
"""ORB descriptor-distance histograms of matched and unmatched Shi-Tomasi pairs (paper section 5,
Figures 2/3), from the real EuRoC frames, and the gate parameters they suggest.

Runs bench_orb_hist (C++) to collect the distances unless --csv is given, then plots:
  left:  matched pairs (known rotation warps; KLT-tracked adjacent real frames)
  right: matched vs unmatched (reversed order; random 5-30 px shifts), as Figure 3
and prints the peak (histogram mode) and spread (standard deviation) of each set next to the
paper's values (matched peak 18.5, unmatched peak 124.7, unmatched sigma 21.8).

Usage (project venv):
  /work/main/.venv/bin/python scripts/orb_histograms.py --out orb_histograms.png
  /work/main/.venv/bin/python scripts/orb_histograms.py --csv distances.csv --out fig.png
"""
import argparse
import csv
import os
import subprocess
import sys
import tempfile

import numpy as np

PAPER = {"matched_peak": 18.5, "unmatched_peak": 124.7, "unmatched_sigma": 21.8}
LABELS = {
    "warp_true": "matched: known rotation warps",
    "klt_true": "matched: KLT, adjacent real frames",
    "reversed": "unmatched: reversed order",
    "shifted": "unmatched: random 5-30 px shifts",
}


def find_tool(root):
    for cand in ("build/core/bench/bench_orb_hist", "build/bench/bench_orb_hist",
                 "../../devel/lib/mono_msckf/bench_orb_hist"):
        path = os.path.join(root, cand)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    return None


def read_csv(path):
    sets = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            sets.setdefault(row["set"], []).append(int(row["distance"]))
    return {k: np.asarray(v) for k, v in sets.items()}


def stats(d):
    """Peak = mode of the 1-wide histogram smoothed over 5 bins; spread = standard deviation."""
    hist = np.bincount(np.clip(d, 0, 256), minlength=257).astype(float)
    smooth = np.convolve(hist, np.ones(5), mode="same")
    return {"n": int(d.size), "peak": float(np.argmax(smooth)), "mean": float(d.mean()), "std": float(d.std())}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--csv", help="distances from bench_orb_hist (default: run it)")
    ap.add_argument("--tool", help="path of bench_orb_hist")
    ap.add_argument("--frame-pairs", type=int, default=40)
    ap.add_argument("--warps", type=int, default=20)
    ap.add_argument("--steer", action="store_true", help="intensity-centroid orientation (paper's exact recipe)")
    ap.add_argument("--out", default="orb_histograms.png")
    args = ap.parse_args()

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    csv_path = args.csv
    if csv_path is None:
        tool = args.tool or find_tool(root)
        if tool is None:
            sys.exit("bench_orb_hist not found: build the core first (cmake -DMONO_MSCKF_CORE_ONLY=ON) or pass --tool")
        csv_path = os.path.join(tempfile.mkdtemp(), "orb_distances.csv")
        subprocess.run([tool, csv_path, str(args.frame_pairs), str(args.warps), "1" if args.steer else "0"],
                       check=True)
    sets = read_csv(csv_path)
    missing = [k for k in LABELS if k not in sets]
    if missing:
        sys.exit("CSV lacks sets: %s" % ", ".join(missing))

    matched = np.concatenate([sets["warp_true"], sets["klt_true"]])
    st = {k: stats(v) for k, v in sets.items()}
    st["matched_all"] = stats(matched)
    print("%-36s %6s %6s %6s %6s" % ("set", "n", "peak", "mean", "std"))
    for k in list(LABELS) + ["matched_all"]:
        s = st[k]
        print("%-36s %6d %6.1f %6.1f %6.1f" % (LABELS.get(k, "matched: all"), s["n"], s["peak"], s["mean"], s["std"]))
    print("paper: matched peak %.1f, unmatched peak %.1f, unmatched sigma %.1f"
          % (PAPER["matched_peak"], PAPER["unmatched_peak"], PAPER["unmatched_sigma"]))
    print("suggested OrbGateOptions: matched_peak %.1f matched_sigma %.1f unmatched_peak %.1f unmatched_sigma %.1f"
          % (st["warp_true"]["peak"], st["warp_true"]["std"], st["reversed"]["peak"], st["reversed"]["std"]))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bins = np.arange(0, 258) - 0.5
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.5))
    for k, c in (("warp_true", "tab:green"), ("klt_true", "tab:olive")):
        ax[0].hist(sets[k], bins=bins, color=c, alpha=0.6, label="%s (peak %.0f)" % (LABELS[k], st[k]["peak"]))
    ax[0].set_title("Matched Shi-Tomasi pairs (cf. paper Fig. 2c)")
    for k, c in (("reversed", "tab:red"), ("shifted", "tab:purple")):
        ax[1].hist(sets[k], bins=bins, color=c, alpha=0.45, density=True,
                   label="%s (peak %.0f, std %.1f)" % (LABELS[k], st[k]["peak"], st[k]["std"]))
    ax[1].hist(matched, bins=bins, color="tab:green", alpha=0.6, density=True,
               label="matched: all (peak %.0f, std %.1f)" % (st["matched_all"]["peak"], st["matched_all"]["std"]))
    for x, name in ((PAPER["matched_peak"], "paper matched peak"), (PAPER["unmatched_peak"], "paper unmatched peak")):
        ax[1].axvline(x, color="k", ls="--", lw=1)
        ax[1].text(x + 2, ax[1].get_ylim()[1] * 0.9, name, rotation=90, va="top", fontsize=8)
    ax[1].set_title("Matched vs unmatched (cf. paper Fig. 3)")
    for a in ax:
        a.set_xlim(0, 256)
        a.set_xlabel("ORB Hamming distance")
        a.legend(fontsize=8)
    ax[0].set_ylabel("pairs")
    ax[1].set_ylabel("density")
    fig.suptitle("ORB descriptor distances, real EuRoC V1_01_easy frames (orientation: %s)"
                 % ("intensity centroid" if args.steer else "none"))
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
