"""Front-end track accuracy against a render's geometry.

Each track's surface point is taken from the rendered depth at its first observation: the ray of
that pixel, scaled by the hit distance. Tracks that start within a few pixels of a depth edge or a
surface boundary are skipped, because their point is ambiguous. The point is then projected with the
true camera pose into every later frame of the track. The difference between that projection and the
tracked pixel is the track's error. The images of a render carry no lens or exposure effects the
projection does not model, so this error is what the tracker adds.

Input: a scripts/simulate folder and the CSV written by `scripts/offline --features-out`.
Prints the median / p90 error by track age and the mean radial error, i.e. whether tracks drift
toward or away from the principal point (a focal-length-like bias). The last line is
TRACK_ERROR_MEDIAN_PX=<all ages> for scripts.
"""
import argparse
import json
import os
import sys

import numpy as np

from .camera import load_camera_yaml
from .errors import InputError
from .simulate import build_world, camera_pose
from .trajectory import make_trajectory

EDGE_HALF_PX = 3          # the 7x7 neighbourhood of a first observation must be one surface...
EDGE_MAX_DEPTH_RATIO = 0.03  # ...with depths within 3 % of its centre


def _trajectory_path(sim, folder):
    """The render's trajectory source: a built-in name or a CSV path, relative paths tried against
    the render folder, its parent and the working directory."""
    src = sim["trajectory"]
    if os.path.isabs(src) or os.path.exists(src):
        return src
    for base in (folder, os.path.dirname(os.path.abspath(folder)), os.getcwd()):
        cand = os.path.join(base, src)
        if os.path.exists(cand):
            return cand
    return src  # a built-in motion name, or make_trajectory reports it


def load_render(folder):
    with open(os.path.join(folder, "simulation.json")) as f:
        sim = json.load(f)
    traj, _ = make_trajectory(_trajectory_path(sim, folder), sim["duration_s"] - sim["still_s"], sim["still_s"])
    cam_dir = os.path.join(folder, "mav0", "cam0")
    true_yaml = os.path.join(cam_dir, "sensor_true.yaml")  # calibration-error renders
    camera = load_camera_yaml(true_yaml if os.path.exists(true_yaml) else os.path.join(cam_dir, "sensor.yaml"))
    stamps = np.loadtxt(os.path.join(cam_dir, "data.csv"), delimiter=",", dtype=np.int64, usecols=0, comments="#")
    # only the geometry is used: textures and noise do not matter
    _, renderer = build_world(traj, camera, sim["seed"], 0.0)
    delay_s = sim.get("image_stamp_delay_s", 0.0)
    return traj, camera, renderer, stamps, delay_s


def read_features(path):
    d = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    if d.size == 0:
        raise InputError(path, None, "no feature observations")
    return d[:, 0], d[:, 1].astype(np.int64), d[:, 2:4], d[:, 4].astype(np.int64)


def track_errors(folder, features_csv, max_tracks=None):
    """Rows (age, error_u, error_v, radial_error) of every observation after a track's first one."""
    traj, cam, rend, stamps, delay_s = load_render(folder)
    t_img, ids, px, age = read_features(features_csv)
    # exposure time on the render's relative clock: the stamp minus the stamp delay
    t_rel = t_img - traj.t0_ns * 1e-9 - delay_s
    order = np.lexsort((t_rel, ids))
    t_rel, ids, px, age = t_rel[order], ids[order], px[order], age[order]
    first = np.r_[True, ids[1:] != ids[:-1]]
    h, w = rend.shape
    points = {}
    for tf in np.unique(t_rel[first]):
        sel = np.nonzero(first & (t_rel == tf))[0]
        if max_tracks is not None and len(points) >= max_tracks:
            break
        R, p = camera_pose(traj, cam, np.array([tf]))
        _, dist, sid = rend.render(R[0], p[0], want_geometry=True)
        for i in sel:
            u, v = int(round(px[i, 0])), int(round(px[i, 1]))
            e = EDGE_HALF_PX
            if u < e or v < e or u >= w - e or v >= h - e:
                continue
            nd = dist[v - e:v + e + 1, u - e:u + e + 1]
            ns = sid[v - e:v + e + 1, u - e:u + e + 1]
            if np.any(ns != ns[e, e]) or (nd.max() - nd.min()) > EDGE_MAX_DEPTH_RATIO * nd[e, e]:
                continue
            ray = cam.undistort(np.array([[(px[i, 0] - cam.cx) / cam.fx, (px[i, 1] - cam.cy) / cam.fy]]))[0]
            # depth of the pixel-centre hit (rays have z = 1): detections lie on pixel centres, and
            # the neighbourhood test above keeps the depth nearly constant around them
            z = float(dist[v, u])
            points[ids[i]] = p[0] + R[0] @ (np.array([ray[0], ray[1], 1.0]) * z)
    rows = []
    poses = {}
    for i in np.nonzero(~first)[0]:
        P = points.get(ids[i])
        if P is None:
            continue
        tf = t_rel[i]
        if tf not in poses:
            poses[tf] = camera_pose(traj, cam, np.array([tf]))
        R, p = poses[tf]
        pc = R[0].T @ (P - p[0])
        if pc[2] <= 0.05:
            continue
        uv = cam.project(pc[None])[0]
        err = px[i] - uv
        radial = uv - np.array([cam.cx, cam.cy])
        nr = np.linalg.norm(radial)
        rows.append((age[i], err[0], err[1], err @ radial / nr if nr > 1e-6 else 0.0))
    return np.array(rows).reshape(-1, 4), len(points), int(first.sum())


def summarize(rows, ages=(2, 3, 5, 10, 15, 20)):
    out = {"observations": int(len(rows))}
    if len(rows) == 0:
        return out
    mag = np.hypot(rows[:, 1], rows[:, 2])
    out["median_px"] = float(np.median(mag))
    out["p90_px"] = float(np.percentile(mag, 90))
    out["mean_radial_px"] = float(rows[:, 3].mean())
    out["by_age"] = {}
    for a in ages:
        m = rows[:, 0] == a
        if m.sum() >= 20:
            out["by_age"][a] = (float(np.median(mag[m])), float(np.percentile(mag[m], 90)), int(m.sum()))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="track_accuracy", description=__doc__.split("\n\n")[0])
    ap.add_argument("--render", required=True, help="scripts/simulate output folder")
    ap.add_argument("--features", required=True, help="CSV from scripts/offline --features-out")
    ap.add_argument("--json", help="also write the summary here")
    args = ap.parse_args(argv)
    try:
        rows, n_points, n_tracks = track_errors(args.render, args.features)
    except (InputError, OSError, KeyError, ValueError) as e:
        print(f"track_accuracy: {e}", file=sys.stderr)
        return 1
    s = summarize(rows)
    s["tracks"], s["tracks_with_a_point"] = n_tracks, n_points
    print(f"tracks {n_tracks}, {n_points} with a clean surface point; {s['observations']} later observations")
    if s["observations"] == 0:
        print("no observation to judge", file=sys.stderr)
        return 1
    print("| track age [frames] | observations | error median [px] | p90 [px] |")
    print("|---|---|---|---|")
    for a, (med, p90, n) in s["by_age"].items():
        print(f"| {a} | {n} | {med:.3f} | {p90:.3f} |")
    print(f"all ages: median {s['median_px']:.3f} px, p90 {s['p90_px']:.3f} px, "
          f"mean radial error {s['mean_radial_px']:+.4f} px")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(s, f, indent=2)
    print(f"TRACK_ERROR_MEDIAN_PX={s['median_px']:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
