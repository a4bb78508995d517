"""Normalized estimation error squared (NEES) of a filter run against ground truth.

Reads the offline runner's covariance.csv (t, then the 3x3 orientation block and the 3x3 position
block of the IMU error-state covariance, row-major; world-frame rotation error) and the trajectory.
The filter defines its own world at initialization (position 0, yaw arbitrary, gravity along -z), so
ground truth is aligned to the estimate by position and yaw at the first associated pose only: the
frame the filter's covariance refers to. NEES near 3 (per 3-dof block) means consistent; above means
over-confident."""
import argparse
import json
import sys

import numpy as np

from .errors import InputError
from .rotations import quat_conj, quat_log, quat_mul, quat_to_rot
from .trajio import associate, read_trajectory


def read_covariance(path):
    try:
        a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as e:
        raise InputError(path, None, f"cannot read covariance: {e}") from None
    if a.shape[1] != 19:
        raise InputError(path, None, f"expected 19 columns (t, P_theta 9, P_pos 9), found {a.shape[1]}")
    return a[:, 0], a[:, 1:10].reshape(-1, 3, 3), a[:, 10:19].reshape(-1, 3, 3)


def _yaw_rotation(r):
    yaw = np.arctan2(r[1, 0], r[0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def compute_nees(traj_path, cov_path, gt_path, max_diff=0.02):
    est = read_trajectory(traj_path)
    gt = read_trajectory(gt_path)
    t_cov, p_th, p_pos = read_covariance(cov_path)
    i_est, i_gt = associate(est.t, gt.t, max_diff)
    if len(i_est) < 10:
        raise InputError(traj_path, None, "fewer than 10 poses associate with the ground truth")
    # Covariance rows are written with the trajectory rows, one per pose, same time stamps.
    k = np.searchsorted(t_cov, est.t[i_est] - 1e-6)
    k = np.clip(k, 0, len(t_cov) - 1)
    ok = np.abs(t_cov[k] - est.t[i_est]) < 1e-3
    i_est, i_gt, k = i_est[ok], i_gt[ok], k[ok]
    r_est = quat_to_rot(est.q[i_est])
    r_gt = quat_to_rot(gt.q[i_gt])
    # World alignment at the first pose: yaw of (R_est0 R_gt0^T), translation matching p0.
    r_align = _yaw_rotation(r_est[0] @ r_gt[0].T)
    p_gt = (r_align @ gt.p[i_gt].T).T
    p_gt += est.p[i_est[0]] - p_gt[0]
    q_align = np.array([np.cos(np.arctan2(r_align[1, 0], r_align[0, 0]) / 2), 0, 0,
                        np.sin(np.arctan2(r_align[1, 0], r_align[0, 0]) / 2)])
    q_gt = quat_mul(np.broadcast_to(q_align, gt.q[i_gt].shape), gt.q[i_gt])
    e_th = quat_log(quat_mul(q_gt, quat_conj(est.q[i_est])))  # world-frame: R_gt = Exp(e) R_est
    e_p = p_gt - est.p[i_est]
    nees_th = np.einsum("ni,ni->n", e_th, np.linalg.solve(p_th[k], e_th[..., None])[..., 0])
    nees_p = np.einsum("ni,ni->n", e_p, np.linalg.solve(p_pos[k], e_p[..., None])[..., 0])
    # Skip the first second after initialization: both errors start at ~0 by construction.
    keep = est.t[i_est] > est.t[i_est[0]] + 1.0
    return {"nees_orientation": float(np.mean(nees_th[keep])), "nees_position": float(np.mean(nees_p[keep])),
            "poses": int(np.sum(keep)), "alignment": "position + yaw at the first pose"}


def main(argv=None):
    p = argparse.ArgumentParser(prog="nees", description=__doc__.split("\n")[0])
    p.add_argument("--traj", required=True, help="trajectory.tum of the offline runner")
    p.add_argument("--cov", required=True, help="covariance.csv of the offline runner")
    p.add_argument("--gt", required=True, help="ground truth (EuRoC CSV or TUM)")
    p.add_argument("--json", default=None)
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        res = compute_nees(args.traj, args.cov, args.gt)
    except InputError as e:
        print(f"nees: error: {e}", file=sys.stderr)
        return 2
    print(f"NEES orientation {res['nees_orientation']:.2f}  position {res['nees_position']:.2f} "
          f"(3 dof each; {res['poses']} poses, aligned by {res['alignment']})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
