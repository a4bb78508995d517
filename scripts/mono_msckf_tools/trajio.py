"""Reading trajectories for evaluate: TUM ('t x y z qx qy qz qw', t in s) and EuRoC CSV
('t_ns, x, y, z, qw, qx, qy, qz, ...'). Errors name the file and the line."""
import numpy as np

from .errors import InputError


class Trajectory:
    """Timestamps (s, float64), positions (N,3), quaternions (N,4, w first) of one file."""

    def __init__(self, t, p, q, path, fmt):
        self.t, self.p, self.q, self.path, self.fmt = t, p, q, path, fmt

    def __len__(self):
        return len(self.t)


def _detect_format(path, first_line):
    if "," in first_line:
        return "euroc"
    return "tum"


def read_trajectory(path):
    try:
        f = open(path, "r")
    except OSError as e:
        raise InputError(path, None, f"cannot read: {e.strerror}") from None
    rows = []
    fmt = None
    lines = []
    with f:
        for lineno, raw in enumerate(f, 1):
            s = raw.strip()
            if not s or s.startswith("#") or s.startswith("%"):
                continue
            if fmt is None:
                fmt = _detect_format(path, s)
            parts = [x for x in (s.split(",") if fmt == "euroc" else s.split())]
            parts = [x.strip() for x in parts if x.strip() != ""]
            if len(parts) < 8:
                kind = ("EuRoC CSV 't_ns,x,y,z,qw,qx,qy,qz'" if fmt == "euroc"
                        else "TUM 't x y z qx qy qz qw'")
                raise InputError(path, lineno, f"expected 8 columns ({kind}), found {len(parts)}")
            try:
                vals = [float(x) for x in parts[:8]]
            except ValueError:
                raise InputError(path, lineno, f"not a number in '{s[:80]}'") from None
            if not np.all(np.isfinite(vals)):
                raise InputError(path, lineno, "non-finite value")
            if fmt == "euroc":
                t = int(parts[0]) * 1e-9 if parts[0].lstrip("-").isdigit() else vals[0] * 1e-9
                p, q = vals[1:4], vals[4:8]
            else:
                t = vals[0]
                p, q = vals[1:4], [vals[7], vals[4], vals[5], vals[6]]
            n = np.linalg.norm(q)
            if abs(n - 1.0) > 0.05:
                raise InputError(path, lineno, f"quaternion norm {n:.4f} is not 1")
            rows.append([t] + list(p) + list(np.array(q) / n))
            lines.append(lineno)
    if not rows:
        raise InputError(path, None, "no poses in file")
    a = np.array(rows, float)
    if fmt == "tum" and np.median(a[:, 0]) > 1e12:  # TUM file with nanosecond stamps
        a[:, 0] *= 1e-9
    order_bad = np.nonzero(np.diff(a[:, 0]) <= 0)[0]
    if order_bad.size:
        i = order_bad[0] + 1
        raise InputError(path, lines[i], "timestamp does not increase")
    return Trajectory(a[:, 0], a[:, 1:4], a[:, 4:8], path, fmt)


def associate(t_est, t_gt, max_diff=0.02, offset=0.0):
    """Index pairs (i_est, i_gt): for each estimate the nearest ground truth within max_diff s."""
    te = t_est + offset
    j = np.searchsorted(t_gt, te)
    j0 = np.clip(j - 1, 0, len(t_gt) - 1)
    j1 = np.clip(j, 0, len(t_gt) - 1)
    pick = np.where(np.abs(t_gt[j0] - te) <= np.abs(t_gt[j1] - te), j0, j1)
    ok = np.abs(t_gt[pick] - te) <= max_diff
    i = np.nonzero(ok)[0]
    g = pick[ok]
    # one estimate per ground-truth pose: keep the closest
    if len(g):
        order = np.lexsort((np.abs(t_gt[g] - te[i]), g))
        i, g = i[order], g[order]
        first = np.concatenate([[True], g[1:] != g[:-1]])
        i, g = i[first], g[first]
        srt = np.argsort(i)
        i, g = i[srt], g[srt]
    return i, g
