"""Smooth continuous-time trajectories: the motion the simulator renders and integrates.

A trajectory is a quintic B-spline in position and a quintic B-spline in the four quaternion
components, normalised on evaluation (q(t) = s(t) / |s(t)|). Both are C4, so the IMU readings
computed here (first derivative of the rotation, second of the position) are the exact
derivatives of the poses the renderer uses. The splines are least-squares fits to samples: of a
EuRoC ground-truth CSV (real flights) or of a built-in analytic motion.
"""
import os

import numpy as np
from scipy.interpolate import make_lsq_spline

from .errors import InputError
from .rotations import (make_sign_continuous, quat_conj, quat_exp, quat_mul, quat_normalize,
                        quat_to_rot, rot_to_quat, rot_angle_deg)

BUILTIN_NAMES = ("figure8", "circle_yaw", "hover_drift", "shake")
DEFAULT_KNOT_SPACING_S = 0.1
SPLINE_DEGREE = 5
MAX_GT_GAP_S = 0.05  # a EuRoC ground truth is at 200 Hz; a longer hole is a gap


class SplineTrajectory:
    """Pose, velocity, acceleration and body angular rate at any time in [t_begin_s, t_end_s]."""

    def __init__(self, pos_spline, quat_spline, t_begin_s, t_end_s, t0_ns, name):
        self.pos_spline = pos_spline
        self.vel_spline = pos_spline.derivative(1)
        self.acc_spline = pos_spline.derivative(2)
        self.quat_spline = quat_spline
        self.quat_dot_spline = quat_spline.derivative(1)
        self.t_begin_s = float(t_begin_s)
        self.t_end_s = float(t_end_s)
        self.t0_ns = int(t0_ns)  # absolute time stamp of t = 0
        self.name = name

    def position(self, t):
        return self.pos_spline(np.asarray(t, float))

    def velocity(self, t):
        return self.vel_spline(np.asarray(t, float))

    def acceleration(self, t):
        return self.acc_spline(np.asarray(t, float))

    def quaternion(self, t):
        return quat_normalize(self.quat_spline(np.asarray(t, float)))

    def gyro(self, t):
        """Body-frame angular rate: q_dot = 0.5 q (x) (0, w_b), with q = s/|s|."""
        t = np.asarray(t, float)
        s = self.quat_spline(t)
        sd = self.quat_dot_spline(t)
        n = np.linalg.norm(s, axis=-1, keepdims=True)
        q = s / n
        qd = sd / n - q * (np.sum(q * sd, axis=-1, keepdims=True) / n)
        return 2.0 * quat_mul(quat_conj(q), qd)[..., 1:]

    def rotation(self, t):
        return quat_to_rot(self.quaternion(t))


def fit_trajectory(t_s, p, q, t0_ns, name, weights=None, knot_spacing_s=DEFAULT_KNOT_SPACING_S):
    """Least-squares quintic B-splines through pose samples (t_s increasing, from 0)."""
    t_s = np.asarray(t_s, float)
    q = make_sign_continuous(quat_normalize(q))
    k = SPLINE_DEGREE
    t_a, t_b = t_s[0], t_s[-1]
    n_int = max(1, int(round((t_b - t_a) / knot_spacing_s)))
    interior = np.linspace(t_a, t_b, n_int + 1)[1:-1]
    knots = np.concatenate([[t_a] * (k + 1), interior, [t_b] * (k + 1)])
    pos = make_lsq_spline(t_s, p, knots, k=k, w=weights)
    quat = make_lsq_spline(t_s, q, knots, k=k, w=weights)
    return SplineTrajectory(pos, quat, t_a, t_b, t0_ns, name)


def fit_residuals(traj, t_s, p, q):
    """RMS position (m) and rotation (deg) difference between the spline and its samples."""
    dp = np.linalg.norm(traj.position(t_s) - p, axis=1)
    da = rot_angle_deg(traj.quaternion(t_s), q)
    return float(np.sqrt(np.mean(dp ** 2))), float(np.sqrt(np.mean(da ** 2)))


# ---------------------------------------------------------------------------------------------
# EuRoC ground-truth CSV

def read_euroc_groundtruth(path):
    """(t_ns int64 array, p (N,3), q (N,4) w first) of a EuRoC state_groundtruth CSV.
    Raises InputError naming the file and line on malformed rows, non-increasing times, gaps."""
    rows, lines = [], []
    if not os.path.isfile(path):
        raise InputError(path, None, "no such file, and not a built-in trajectory (built-ins: "
                         f"{', '.join(BUILTIN_NAMES)})")
    with open(path, "r") as f:
        for lineno, raw in enumerate(f, 1):
            s = raw.strip()
            if not s or s.startswith("#") or s.startswith("%"):
                continue
            parts = [x.strip() for x in s.split(",")]
            if len(parts) < 8:
                raise InputError(path, lineno, f"expected at least 8 comma-separated columns "
                                 f"(timestamp_ns, p xyz, q wxyz), found {len(parts)}")
            try:
                stamp = int(parts[0])
                vals = [float(x) for x in parts[1:8]]
            except ValueError:
                raise InputError(path, lineno, f"not a number in '{s[:80]}'") from None
            if not np.all(np.isfinite(vals)):
                raise InputError(path, lineno, "non-finite value")
            nq = np.linalg.norm(vals[3:7])
            if abs(nq - 1.0) > 0.01:
                raise InputError(path, lineno, f"quaternion norm {nq:.4f} is not 1")
            rows.append([stamp] + vals)
            lines.append(lineno)
    if len(rows) < 10:
        raise InputError(path, None, f"only {len(rows)} data rows; need at least 10")
    t_ns = np.array([r[0] for r in rows], dtype=np.int64)
    data = np.array([r[1:] for r in rows], float)
    dt = np.diff(t_ns) * 1e-9
    bad = np.nonzero(dt <= 0)[0]
    if bad.size:
        i = bad[0] + 1
        raise InputError(path, lines[i], "timestamp does not increase")
    gaps = np.nonzero(dt > MAX_GT_GAP_S)[0]
    if gaps.size:
        i = gaps[0] + 1
        raise InputError(path, lines[i], f"gap of {dt[gaps[0]]:.3f} s in the trajectory "
                         f"(more than {MAX_GT_GAP_S} s since the previous row, line {lines[i - 1]})")
    return t_ns, data[:, 0:3], data[:, 3:7]


def _smoothstep_time_warp(t, ramp_s):
    """tau(t) with tau'(0) = tau''(0) = 0 and tau' = 1 after ramp_s: motions start from rest."""
    x = np.clip(t / ramp_s, 0.0, 1.0)
    tau = ramp_s * (x ** 3 - 0.5 * x ** 4)
    return np.where(t < ramp_s, tau, 0.5 * ramp_s + (t - ramp_s))


def _look_quaternion(yaw, pitch, roll):
    """EuRoC-like body attitude: body x up, body z (the camera's optical axis) horizontal at
    `yaw`, then pitched (nose down for positive pitch) and rolled about the optical axis."""
    n = len(yaw)
    base = np.zeros((n, 3, 3))
    fwd = np.stack([np.cos(yaw), np.sin(yaw), np.zeros(n)], 1)
    up = np.tile([0.0, 0.0, 1.0], (n, 1))
    right = np.cross(fwd, up)  # body y = z x x
    base[:, :, 0] = up
    base[:, :, 1] = right
    base[:, :, 2] = fwd
    q = rot_to_quat(base)
    # pitch about body y, roll about body z (optical axis)
    q = quat_mul(q, quat_exp(np.stack([np.zeros(n), pitch, np.zeros(n)], 1)))
    q = quat_mul(q, quat_exp(np.stack([np.zeros(n), np.zeros(n), roll], 1)))
    return q


def builtin_motion(name, tau):
    """Analytic motion (positions, quaternions) at warped times tau, centred at (0, 0, 1.5)."""
    z = np.zeros_like(tau)
    if name == "figure8":
        w = 2 * np.pi / 20.0
        p = np.stack([2.2 * np.sin(w * tau), 1.4 * np.sin(2 * w * tau),
                      1.5 + 0.3 * np.sin(0.5 * w * tau)], 1)
        yaw = 0.9 * np.sin(w * tau) + 0.3 * np.sin(2.3 * w * tau)
        pitch = 0.15 * np.sin(1.7 * w * tau)
        roll = 0.12 * np.sin(2.9 * w * tau)
    elif name == "circle_yaw":
        w = 2 * np.pi / 16.0
        p = np.stack([1.6 * np.cos(w * tau) - 1.6, 1.6 * np.sin(w * tau),
                      1.4 + 0.25 * np.sin(2 * w * tau)], 1)
        yaw = w * tau + 0.8 * np.sin(0.6 * tau)  # heading plus yaw sweeps
        pitch = 0.1 * np.sin(0.9 * tau)
        roll = 0.1 * np.sin(1.3 * tau)
    elif name == "hover_drift":
        p = np.stack([0.4 * np.sin(0.13 * tau), 0.3 * np.sin(0.09 * tau + 0.5),
                      1.5 + 0.1 * np.sin(0.2 * tau)], 1)
        yaw = 0.25 * np.sin(0.11 * tau)
        pitch = 0.03 * np.sin(0.3 * tau)
        roll = 0.03 * np.sin(0.23 * tau)
    elif name == "shake":
        p = np.stack([0.08 * np.sin(2 * np.pi * 1.3 * tau) + 0.3 * np.sin(0.2 * tau),
                      0.07 * np.sin(2 * np.pi * 1.7 * tau + 1.0),
                      1.5 + 0.06 * np.sin(2 * np.pi * 2.1 * tau + 0.3)], 1)
        yaw = 0.35 * np.sin(2 * np.pi * 0.9 * tau) + 0.3 * np.sin(0.15 * tau)
        pitch = 0.25 * np.sin(2 * np.pi * 1.1 * tau + 0.4)
        roll = 0.2 * np.sin(2 * np.pi * 1.4 * tau + 0.8)
    else:
        raise InputError(None, None, f"unknown built-in trajectory '{name}' "
                         f"(choose one of {', '.join(BUILTIN_NAMES)} or a EuRoC CSV path)")
    del z
    return p, _look_quaternion(yaw, pitch, roll)


BUILTIN_T0_NS = 1403715273262142976  # EuRoC-like absolute clock for built-in trajectories


def make_trajectory(source, duration_s=None, still_s=3.0, knot_spacing_s=DEFAULT_KNOT_SPACING_S,
                    rate_hz=200.0):
    """Trajectory of `source` (a built-in name or a EuRoC CSV path) with `still_s` seconds at the
    first pose prepended; `duration_s` limits the motion part. Returns (traj, info dict)."""
    ramp_s = 2.0
    if source in BUILTIN_NAMES:
        dur = 60.0 if duration_s is None else float(duration_s)
        tm = np.arange(0.0, dur + 1e-9, 1.0 / rate_hz)
        p, q = builtin_motion(source, _smoothstep_time_warp(tm, ramp_s))
        t0_ns = BUILTIN_T0_NS
        name = source
    else:
        t_ns, p, q = read_euroc_groundtruth(source)
        tm = (t_ns - t_ns[0]) * 1e-9
        if duration_s is not None:
            keep = tm <= float(duration_s) + 1e-9
            tm, p, q, t_ns = tm[keep], p[keep], q[keep], t_ns[keep]
        t0_ns = int(t_ns[0]) - int(round(still_s * 1e9))
        name = str(source)
        dur = tm[-1]
    if dur < 1.0:
        raise InputError(source if source not in BUILTIN_NAMES else None, None,
                         f"trajectory too short ({dur:.2f} s of motion)")
    # still period: samples of the first pose, weighted up so the spline stays put there
    n_still = int(round(still_s * rate_hz))
    t_still = np.arange(n_still) / rate_hz
    ts = np.concatenate([t_still, still_s + tm])
    ps = np.concatenate([np.repeat(p[:1], n_still, 0), p])
    qs = np.concatenate([np.repeat(q[:1], n_still, 0), q])
    w = np.concatenate([np.full(n_still, 10.0), np.ones(len(tm))])
    traj = fit_trajectory(ts, ps, qs, t0_ns, name, weights=w, knot_spacing_s=knot_spacing_s)
    rms_p, rms_a = fit_residuals(traj, ts[n_still:], ps[n_still:], qs[n_still:])
    info = {"fit_rms_pos_m": rms_p, "fit_rms_rot_deg": rms_a, "still_s": still_s,
            "motion_s": float(dur), "samples_p": ps}
    return traj, info
