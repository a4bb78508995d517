"""scripts/flying_start_benchmark: starts from motion on rendered sequences (issue 10 item 5).

For each ASL folder (a rendered sequence with a still start and ground truth) the offline runner
is run once from the beginning (the static start, the reference) and once per start time with
`--start-s S` (the recording begins in flight: no still part). Per flying start:
  - initialized within --max-delay-s of data (success), the delay;
  - at hand-over: metric scale error of the initializer's keyframe window (Sim(3) fit of its
    positions to the truth), gravity-direction (roll/pitch) error, velocity error (yaw aligned),
    gyro-bias error, NEES of the handed-over state over its 11 observable dof (roll, pitch,
    velocity, gyro and accelerometer bias; yaw and position are the gauge);
  - ATE (SE(3)) of the rest of the run beside the static start's ATE over the same span;
  - the initializer's cost: wall time of every attempt (timing.csv be_dynamic_init_ms) and the
    real-time factor from the first frame to 0.5 s after the hand-over.
Prints one row per run, a table per motion and the totals; --json writes everything.
"""
import argparse
import csv
import json
import os
import re
import subprocess
import sys

import numpy as np

from .evaluate import align
from .rotations import quat_to_rot
from .trajio import associate, read_trajectory

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OBSERVABLE = [0, 1, 3, 4, 5, 9, 10, 11, 12, 13, 14]  # roll, pitch, v, bg, ba in [dth dv dp dbg dba]


def read_truth(asl_dir):
    path = os.path.join(asl_dir, "mav0", "state_groundtruth_estimate0", "data.csv")
    a = np.loadtxt(path, delimiter=",", comments="#")
    return {"t": a[:, 0] * 1e-9, "p": a[:, 1:4], "q": a[:, 4:8], "v": a[:, 8:11], "bg": a[:, 11:14],
            "ba": a[:, 14:17], "path": path}


def nearest(truth, t, max_diff=0.01):
    i = int(np.clip(np.searchsorted(truth["t"], t), 1, len(truth["t"]) - 1))
    i = i - 1 if abs(truth["t"][i - 1] - t) <= abs(truth["t"][i] - t) else i
    if abs(truth["t"][i] - t) > max_diff:
        raise RuntimeError(f"no ground truth within {max_diff} s of t = {t:.3f}")
    return i


def skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def log_so3(R):
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    ang = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if ang < 1e-9:
        return 0.5 * w
    return ang / (2.0 * np.sin(ang)) * w


def rot_z(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def read_initializations(out_dir):
    rows = []
    with open(os.path.join(out_dir, "initialization.csv")) as f:
        for r in csv.DictReader(f):
            P = np.array([float(r[f"P{i}_{j}"]) for i in range(15) for j in range(15)]).reshape(15, 15)
            g = lambda *k: np.array([float(r[x]) for x in k])
            rows.append({"t": float(r["t"]), "method": r["method"], "p": g("px", "py", "pz"),
                         "q": g("qw", "qx", "qy", "qz"), "v": g("vx", "vy", "vz"), "bg": g("bgx", "bgy", "bgz"),
                         "ba": g("bax", "bay", "baz"), "P": P})
    window = {}
    with open(os.path.join(out_dir, "initialization_window.csv")) as f:
        for r in csv.DictReader(f):
            window.setdefault(int(r["init"]), []).append([float(r["t"]), float(r["px"]), float(r["py"]), float(r["pz"])])
    return rows, {k: np.array(v) for k, v in window.items()}


def handover_errors(init, window, truth):
    """Errors of the handed-over state against the truth at its time (yaw aligned: yaw is the gauge)."""
    i = nearest(truth, init["t"])
    R_est = quat_to_rot(init["q"][None, :])[0]
    R_gt = quat_to_rot(truth["q"][i][None, :])[0]
    D = R_gt @ R_est.T
    yaw = np.arctan2(D[1, 0] - D[0, 1], D[0, 0] + D[1, 1])
    Rz = rot_z(yaw)
    R_al, v_al = Rz @ R_est, Rz @ init["v"]
    T = np.eye(15)
    T[0:3, 0:3] = T[3:6, 3:6] = T[6:9, 6:9] = Rz
    P = T @ init["P"] @ T.T
    e = np.zeros(15)
    e[0:3] = log_so3(R_gt @ R_al.T)  # world-frame (left) rotation error, as the filter's
    e[3:6] = truth["v"][i] - v_al
    e[9:12] = truth["bg"][i] - init["bg"]
    e[12:15] = truth["ba"][i] - init["ba"]
    idx = np.array(OBSERVABLE)
    Ps = P[np.ix_(idx, idx)]
    nees = float(e[idx] @ np.linalg.solve(Ps, e[idx]))
    z = np.array([0.0, 0.0, 1.0])
    grav = np.degrees(np.arccos(np.clip((R_est.T @ z) @ (R_gt.T @ z), -1.0, 1.0)))
    out = {"gravity_deg": float(grav), "velocity_m_s": float(np.linalg.norm(e[3:6])),
           "gyro_bias_rad_s": float(np.linalg.norm(e[9:12])), "nees11": nees, "scale_error_pct": None}
    if window is not None and len(window) >= 3:
        pg = np.array([truth["p"][nearest(truth, t)] for t in window[:, 0]])
        s, _, _ = align(window[:, 1:4], pg, "sim3")
        out["scale_error_pct"] = float(abs(s - 1.0) * 100.0)
    return out


def ate_over(est_path, truth, t_from):
    est = read_trajectory(est_path)
    keep = est.t >= t_from - 1e-6
    ie, ig = associate(est.t[keep], truth["t"], 0.01)
    pe, pg = est.p[keep][ie], truth["p"][ig]
    if len(pe) < 10:
        return None
    s, R, t = align(pe, pg, "se3")
    return float(np.sqrt(np.mean(np.sum((pe @ R.T + t - pg) ** 2, axis=1))))


def run_offline(offline, asl_dir, out_dir, start_s, config):
    os.makedirs(out_dir, exist_ok=True)
    cmd = [offline, "--input", asl_dir, "--out", out_dir, "--quiet"]
    if config:
        cmd += ["--config", config]
    if start_s > 0:
        cmd += ["--start-s", f"{start_s:g}"]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    with open(os.path.join(out_dir, "offline.log"), "w") as f:
        f.write(r.stdout)
    return r.stdout


def first_image_t(log):
    m = re.search(r"^start: .* \(t = ([0-9.]+) s\)", log, re.M)
    return float(m.group(1)) if m else None


def start_cost(out_dir, t_first, t_init):
    """Attempt times (ms) and the real-time factor from the first frame to 0.5 s after hand-over."""
    attempts, work_ms, t_end = [], 0.0, None
    with open(os.path.join(out_dir, "timing.csv")) as f:
        for r in csv.DictReader(f):
            t = float(r["t"])
            if float(r.get("be_dynamic_init_ms", 0) or 0) > 0:
                attempts.append(float(r["be_dynamic_init_ms"]))
            if t_init is not None and t <= t_init + 0.5:
                work_ms += float(r["frontend_ms"]) + float(r["backend_ms"])
                t_end = t
    rtf = (t_end - t_first) / (work_ms * 1e-3) if t_end and work_ms > 0 else None
    return attempts, rtf


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("asl_dirs", nargs="+", help="rendered ASL folders (with a still start and ground truth)")
    ap.add_argument("--out", required=True, help="output folder (one sub-folder per run)")
    ap.add_argument("--starts", default="8,17,26,35,44", help="start times in s from the first image")
    ap.add_argument("--max-delay-s", type=float, default=2.0, help="success: initialized within this much data")
    ap.add_argument("--config", default=None, help="offline runner config (default: config/euroc.yaml)")
    ap.add_argument("--reuse", action="store_true", help="evaluate existing runs, do not run again")
    ap.add_argument("--offline", default=os.path.join(ROOT, "scripts", "offline"),
                    help="offline runner command (e.g. a copy, so that a rebuild cannot change it mid-run)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    starts = [float(x) for x in args.starts.split(",")]
    runs = []
    for asl in args.asl_dirs:
        name = os.path.basename(os.path.normpath(asl))
        motion = re.sub(r"_s\d+.*$", "", name)
        truth = read_truth(asl)
        static_dir = os.path.join(args.out, name, "static")
        if not args.reuse:
            run_offline(args.offline, asl, static_dir, 0.0, args.config)
        static_traj = os.path.join(static_dir, "trajectory.tum")
        for s0 in starts:
            d = os.path.join(args.out, name, f"start_{s0:g}")
            log = run_offline(args.offline, asl, d, s0, args.config) if not args.reuse else open(os.path.join(d, "offline.log")).read()
            t_first = first_image_t(log)
            inits, windows = read_initializations(d)
            row = {"sequence": name, "motion": motion, "start_s": s0, "initialized": bool(inits)}
            if inits:
                init = inits[0]
                row.update(method=init["method"], delay_s=init["t"] - t_first,
                           resets=len(inits) - 1, **handover_errors(init, windows.get(0), truth))
                row["ate_m"] = ate_over(os.path.join(d, "trajectory.tum"), truth, init["t"])
                row["ate_static_m"] = ate_over(static_traj, truth, init["t"])
            row["success"] = bool(inits) and row["delay_s"] <= args.max_delay_s + 1e-6
            attempts, rtf = start_cost(d, t_first, inits[0]["t"] if inits else None)
            row.update(attempts_ms=attempts, start_realtime_factor=rtf)
            runs.append(row)
            fmt = lambda v, f: "-" if v is None else f % v
            print(f"{name:28s} from {s0:4.0f} s: " + (
                f"{row['method']} after {row['delay_s']:.2f} s, scale {fmt(row['scale_error_pct'], '%.2f')} %, "
                f"gravity {row['gravity_deg']:.2f} deg, velocity {row['velocity_m_s']:.3f} m/s, "
                f"bg {row['gyro_bias_rad_s']:.4f} rad/s, NEES {row['nees11']:.1f}, "
                f"ATE {fmt(row['ate_m'], '%.4f')} m vs static {fmt(row['ate_static_m'], '%.4f')} m, "
                f"attempts {len(attempts)} ({fmt(np.median(attempts) if attempts else None, '%.0f')} ms median), "
                f"start RTF {fmt(rtf, '%.1f')}" if inits else "never initialized"), flush=True)
    summarize(runs)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(runs, f, indent=1)
    return 0


def summarize(runs):
    def col(rs, k):
        return np.array([r[k] for r in rs if r.get(k) is not None], float)

    print("\n| motion | initialized ≤ 2 s | delay median / max [s] | scale err mean / max [%] | gravity mean / max [°] "
          "| velocity mean / max [m/s] | gyro bias median [rad/s] | NEES (11 dof) mean | ATE flying / static [m] "
          "| ratio | attempt median / max [ms] | RTF while starting (min) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    groups = sorted(set(r["motion"] for r in runs)) + ["all"]
    for m in groups:
        rs = [r for r in runs if m == "all" or r["motion"] == m]
        ok = [r for r in rs if r["initialized"]]
        att = np.concatenate([np.array(r["attempts_ms"], float) for r in rs]) if rs else np.array([])
        d, sc, gr, ve = col(ok, "delay_s"), col(ok, "scale_error_pct"), col(ok, "gravity_deg"), col(ok, "velocity_m_s")
        bg, ne, af, ast = col(ok, "gyro_bias_rad_s"), col(ok, "nees11"), col(ok, "ate_m"), col(ok, "ate_static_m")
        rtf = col(ok, "start_realtime_factor")
        f2 = lambda a, f="%.2f": (f % np.mean(a) + " / " + f % np.max(a)) if len(a) else "-"
        print(f"| {m} | {sum(r['success'] for r in rs)}/{len(rs)} | "
              f"{(np.median(d) if len(d) else float('nan')):.2f} / {(np.max(d) if len(d) else float('nan')):.2f} | "
              f"{f2(sc)} | {f2(gr)} | {f2(ve, '%.3f')} | {(np.median(bg) if len(bg) else float('nan')):.4f} | "
              f"{(np.mean(ne) if len(ne) else float('nan')):.1f} | "
              f"{(np.mean(af) if len(af) else float('nan')):.4f} / {(np.mean(ast) if len(ast) else float('nan')):.4f} | "
              f"{(np.mean(af) / np.mean(ast) if len(af) and len(ast) else float('nan')):.2f} | "
              f"{(np.median(att) if len(att) else float('nan')):.0f} / {(np.max(att) if len(att) else float('nan')):.0f} | "
              f"{(np.min(rtf) if len(rtf) else float('nan')):.1f} |")


if __name__ == "__main__":
    sys.exit(main())
