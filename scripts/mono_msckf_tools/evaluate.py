"""scripts/evaluate: accuracy of an estimated trajectory against ground truth.

ATE after alignment (se3 = Umeyama without scale, the seed paper's protocol; posyaw = position +
yaw, the 4-DoF VIO gauge; sim3 = with scale; evo's Umeyama), RPE over 7..35 m sub-trajectories
(evo's RPE, all pairs within 1 % of each length, KITTI/rpg style; independent of the alignment
except for sim3's scale), path length, drift. Reading stays here (trajio.py): its messages name the
file and the line of a bad row.
The last printed line is ATE_RMSE_M=<value>.
"""
import argparse
import json
import os
import sys

import numpy as np

from .errors import InputError
from .rotations import quat_mul, rot_to_quat, rot_angle_deg
from .trajio import associate, read_trajectory

RPE_LENGTHS_M = (7.0, 14.0, 21.0, 28.0, 35.0)


def align(p_est, p_gt, mode):
    """(s, R, t) with p_gt ~ s R p_est + t."""
    if mode in ("se3", "sim3"):
        from evo.core.geometry import GeometryException, umeyama_alignment
        try:
            R, t, s = umeyama_alignment(p_est.T, p_gt.T, with_scale=(mode == "sim3"))
        except GeometryException as e:
            raise InputError(None, None, f"{mode} alignment impossible ({e}): the matched "
                             "positions are (nearly) collinear; try --align posyaw") from None
        return float(s), R, t
    if mode == "posyaw":
        me, mg = p_est.mean(0), p_gt.mean(0)
        a, b = p_est - me, p_gt - mg
        # yaw maximising sum b . Rz(yaw) a (closed form in the x-y plane)
        sxy = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        sxx = np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
        yaw = np.arctan2(sxy, sxx)
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return 1.0, R, mg - R @ me
    raise InputError(None, None, f"unknown alignment '{mode}' (se3, posyaw, sim3)")


def _stats(x):
    x = np.asarray(x, float)
    return {"rmse": float(np.sqrt(np.mean(x ** 2))), "mean": float(np.mean(x)),
            "median": float(np.median(x)), "max": float(np.max(x)), "std": float(np.std(x)),
            "n": int(len(x))}


def rpe(p_gt, q_gt, p_est, q_est, lengths=RPE_LENGTHS_M):
    """evo's relative pose error over sub-trajectories of each length: every pose pair whose
    ground-truth path between them is the length within 1 % (evo's all-pairs mode)."""
    from evo.core import metrics
    from evo.core.metrics import PoseRelation, Unit
    from evo.core.trajectory import PosePath3D
    ref = PosePath3D(positions_xyz=p_gt, orientations_quat_wxyz=q_gt)
    est = PosePath3D(positions_xyz=p_est, orientations_quat_wxyz=q_est)
    path_m = float(np.sum(np.linalg.norm(np.diff(p_gt, axis=0), axis=1)))
    out = {}
    for d in lengths:
        if d > path_m:
            continue
        # One pair search (evo's is O(n^2)) for both errors: the angle is read from the same E.
        m = metrics.RPE(PoseRelation.translation_part, delta=d, delta_unit=Unit.meters, rel_delta_tol=0.01,
                        all_pairs=True, pairs_from_reference=True)
        try:
            m.process_data((ref, est))
        except metrics.MetricsException:  # no pair of that length
            continue
        te = m.error
        cos = (np.trace(np.asarray(m.E)[:, :3, :3], axis1=1, axis2=2) - 1.0) / 2.0
        ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        out[f"{d:g}"] = {"trans_m": _stats(te), "trans_pct": float(np.mean(te) / d * 100),
                         "rot_deg": _stats(ang), "rot_deg_per_m": float(np.mean(ang) / d)}
    return out


def evaluate(est_path, gt_path, mode="se3", max_diff=0.02, offset=0.0):
    est = read_trajectory(est_path)
    gt = read_trajectory(gt_path)
    ie, ig = associate(est.t, gt.t, max_diff, offset)
    if len(ie) < 3:
        raise InputError(est_path, None, f"only {len(ie)} estimate poses match a ground-truth "
                         f"time stamp within {max_diff} s (need 3); check the clocks/units")
    pe, qe = est.p[ie], est.q[ie]
    pg, qg = gt.p[ig], gt.q[ig]
    try:
        s, R, t = align(pe, pg, mode)
    except InputError as e:
        raise InputError(est_path, None, e.message) from None
    pa = s * pe @ R.T + t
    qa = quat_mul(rot_to_quat(R), qe)
    e_pos = np.linalg.norm(pa - pg, axis=1)
    e_rot = rot_angle_deg(qg, qa)
    path_len = float(np.sum(np.linalg.norm(np.diff(pg, axis=0), axis=1)))
    rel = rpe(pg, qg, pa, qa)
    res = {
        "estimate": os.path.abspath(est_path), "groundtruth": os.path.abspath(gt_path),
        "format_estimate": est.fmt, "format_groundtruth": gt.fmt,
        "alignment": mode, "scale": s, "R_align": R.tolist(), "t_align": np.asarray(t).tolist(),
        "poses_estimate": len(est), "poses_groundtruth": len(gt), "poses_matched": int(len(ie)),
        "max_time_diff_s": max_diff, "time_offset_s": offset,
        "duration_s": float(est.t[ie[-1]] - est.t[ie[0]]),
        "path_length_m": path_len,
        "ate_pos_m": _stats(e_pos), "ate_rot_deg": _stats(e_rot),
        "rpe": rel,
        "final_drift_pct": float(e_pos[-1] / path_len * 100) if path_len > 0 else None,
        "rpe_drift_pct": (float(np.mean([v["trans_pct"] for v in rel.values()])) if rel else None),
    }
    series = {"t": est.t[ie], "p_gt": pg, "p_est": pa, "e_pos": e_pos, "e_rot": e_rot}
    return res, series


def write_plots(res, series, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(out_dir, exist_ok=True)
    pg, pa, t = series["p_gt"], series["p_est"], series["t"] - series["t"][0]
    written = []
    for name, (a, b, la, lb) in {"top_view.png": (0, 1, "x [m]", "y [m]"),
                                 "side_view.png": (0, 2, "x [m]", "z [m]")}.items():
        fig, ax = plt.subplots(figsize=(7, 6))
        ax.plot(pg[:, a], pg[:, b], "k-", lw=1.2, label="ground truth")
        ax.plot(pa[:, a], pa[:, b], "r-", lw=1.0, label=f"estimate ({res['alignment']} aligned)")
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect("equal", "datalim")
        ax.grid(True, alpha=0.3)
        ax.legend()
        ax.set_title(f"{name[:-4].replace('_', ' ')}: ATE rmse {res['ate_pos_m']['rmse']:.3f} m")
        fig.tight_layout()
        path = os.path.join(out_dir, name)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    axs[0].plot(t, series["e_pos"], "b-", lw=1)
    axs[0].set_ylabel("position error [m]")
    axs[1].plot(t, series["e_rot"], "m-", lw=1)
    axs[1].set_ylabel("orientation error [deg]")
    axs[1].set_xlabel("time [s]")
    for ax in axs:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"ATE over time ({res['alignment']} alignment)")
    fig.tight_layout()
    path = os.path.join(out_dir, "error_over_time.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written


def print_report(res):
    a, r = res["ate_pos_m"], res["ate_rot_deg"]
    print(f"estimate     {res['estimate']} ({res['poses_estimate']} poses, {res['format_estimate']})")
    print(f"groundtruth  {res['groundtruth']} ({res['poses_groundtruth']} poses, {res['format_groundtruth']})")
    print(f"associated   {res['poses_matched']} poses within {res['max_time_diff_s']} s over "
          f"{res['duration_s']:.1f} s")
    print(f"alignment    {res['alignment']}" + (f" (scale {res['scale']:.4f})" if res['alignment'] == 'sim3' else ""))
    print(f"path length  {res['path_length_m']:.2f} m")
    print(f"ATE position rmse {a['rmse']:.4f}  mean {a['mean']:.4f}  median {a['median']:.4f}  "
          f"max {a['max']:.4f} m")
    print(f"ATE rotation rmse {r['rmse']:.3f}  mean {r['mean']:.3f}  median {r['median']:.3f}  "
          f"max {r['max']:.3f} deg")
    for d, v in res["rpe"].items():
        print(f"RPE {float(d):4.0f} m   trans rmse {v['trans_m']['rmse']:.4f} m (mean {v['trans_pct']:.2f} %)"
              f"  rot mean {v['rot_deg']['mean']:.3f} deg  (n={v['trans_m']['n']})")
    if not res["rpe"]:
        print("RPE          path shorter than 7 m: no RPE lengths")
    if res["rpe_drift_pct"] is not None:
        print(f"drift        {res['rpe_drift_pct']:.2f} % of distance (mean RPE over the lengths)")
    if res["final_drift_pct"] is not None:
        print(f"final error  {res['final_drift_pct']:.2f} % of the path length (aligned end point)")


def main(argv=None):
    p = argparse.ArgumentParser(
        prog="evaluate", description="Evaluate an estimated trajectory (TUM or EuRoC CSV) against "
        "ground truth (EuRoC CSV or TUM). Prints ATE/RPE; the last line is ATE_RMSE_M=<value>.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--est", required=True, help="estimate: TUM 't x y z qx qy qz qw' or EuRoC CSV")
    p.add_argument("--gt", required=True, help="ground truth: EuRoC CSV (state_groundtruth) or TUM")
    p.add_argument("--align", choices=("se3", "posyaw", "sim3"), default="se3",
                   help="alignment before ATE: se3 (Umeyama, no scale), posyaw (4-DoF), sim3")
    p.add_argument("--json", default=None, help="write the figures as JSON here")
    p.add_argument("--plots", default=None, help="write PNG plots into this folder")
    p.add_argument("--max-diff", type=float, default=0.02, help="max time difference to associate (s)")
    p.add_argument("--t-offset", type=float, default=0.0, help="added to the estimate's time stamps (s)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        res, series = evaluate(args.est, args.gt, args.align, args.max_diff, args.t_offset)
    except InputError as e:
        print(f"evaluate: error: {e}", file=sys.stderr)
        print("ATE_RMSE_M=nan")
        return 2
    print_report(res)
    if args.plots:
        for f in write_plots(res, series, args.plots):
            print(f"wrote        {f}")
    if args.json:
        d = os.path.dirname(os.path.abspath(args.json))
        os.makedirs(d, exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
        print(f"wrote        {args.json}")
    print(f"ATE_RMSE_M={res['ate_pos_m']['rmse']:.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
