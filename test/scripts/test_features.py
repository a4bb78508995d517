"""Rendered images work for a feature front-end like real EuRoC frames: Shi-Tomasi finds as many
corners, KLT tracks between consecutive frames agree with the true optical flow (computed from the
renderer's depth and the ground-truth poses: no texture flicker or aliasing), ORB matches are
mostly right, and occlusion edges exist (depth jumps in the image)."""
import glob
import os

import cv2
import numpy as np

from mono_msckf_tools.camera import CameraModel
from mono_msckf_tools.simulate import build_world, camera_pose
from mono_msckf_tools.trajectory import make_trajectory


def shi_tomasi(img, n=300):
    pts = cv2.goodFeaturesToTrack(img, n, 0.01, 12)
    return np.zeros((0, 1, 2), np.float32) if pts is None else pts


def true_flow(cam, r, img_geom, R0, p0, R1, p1, pts):
    """Where pixels pts of frame 0 land in frame 1, from the rendered depth."""
    t = img_geom[1]
    h, w = t.shape
    u = np.clip(np.rint(pts[:, 0]).astype(int), 0, w - 1)
    v = np.clip(np.rint(pts[:, 1]).astype(int), 0, h - 1)
    # the ray of the exact (sub-pixel) corner position: bilinear in the ray map is overkill,
    # use the nearest pixel's ray and depth (corners are not on depth edges: checked below)
    ray = r.rays[v, u].astype(float)
    Xw = p0 + (ray * t[v, u, None].astype(float)) @ R0.T
    Xc1 = (Xw - p1) @ R1
    return cam.project(Xc1), u, v


def test_feature_tracking_like_real_data(shared_data):
    real = sorted(glob.glob(os.path.join(shared_data, "euroc/V1_01_easy_first5s/mav0/cam0/data/*.png")))
    real_counts = [len(shi_tomasi(cv2.imread(f, 0))) for f in real[::20]]
    traj, _ = make_trajectory(os.path.join(shared_data, "euroc_groundtruth/V1_02_medium.csv"),
                              duration_s=40, still_s=3.0)
    cam = CameraModel.euroc_cam0()
    _, r = build_world(traj, cam, seed=0, image_noise=1.5, texture_size=1024)
    times = np.arange(10.0, 40.0, 2.5)  # pairs of consecutive frames across the flight
    counts, klt_ok, klt_err, orb_good, edge_frac = [], [], [], [], []
    orb = cv2.ORB_create(500)
    bf = cv2.BFMatcher(cv2.NORM_HAMMING)
    for k, t0 in enumerate(times):
        (R0, R1), (p0, p1) = camera_pose(traj, cam, np.array([t0, t0 + 0.05]))
        g0 = r.render(R0, p0, noise_seed=2 * k + 1, want_geometry=True)
        i0 = g0[0]
        i1 = r.render(R1, p1, noise_seed=2 * k + 2)
        pts = shi_tomasi(i0)
        counts.append(len(pts))
        # depth discontinuities: occlusion edges
        depth = g0[1] * r.ray_norm
        jump = np.abs(np.diff(depth, axis=1)) / depth[:, 1:] > 0.15
        edge_frac.append(jump.sum())
        nxt, st, _ = cv2.calcOpticalFlowPyrLK(i0, i1, pts, None, winSize=(21, 21), maxLevel=3)
        back, st2, _ = cv2.calcOpticalFlowPyrLK(i1, i0, nxt, None, winSize=(21, 21), maxLevel=3)
        fb = np.linalg.norm(back - pts, axis=2).ravel()
        ok = (st.ravel() == 1) & (st2.ravel() == 1) & (fb < 0.5)
        klt_ok.append(ok.mean())
        pred, u, v = true_flow(cam, r, g0, R0, p0, R1, p1, pts[:, 0].astype(float))
        # ignore corners next to a depth jump (their 'true' flow is ambiguous: KLT outliers)
        dwin = np.array([np.ptp(depth[max(0, vv - 3):vv + 4, max(0, uu - 3):uu + 4]) / depth[vv, uu]
                         for uu, vv in zip(u, v)])
        sel = ok & (dwin < 0.05)
        klt_err.append(np.median(np.linalg.norm(nxt[sel, 0] - pred[sel], axis=1)))
        k0, d0 = orb.detectAndCompute(i0, None)
        k1, d1 = orb.detectAndCompute(i1, None)
        m = [a for a, b in bf.knnMatch(d0, d1, k=2) if a.distance < 0.8 * b.distance]
        p0m = np.array([k0[a.queryIdx].pt for a in m])
        p1m = np.array([k1[a.trainIdx].pt for a in m])
        pr, _, _ = true_flow(cam, r, g0, R0, p0, R1, p1, p0m)
        orb_good.append(np.mean(np.linalg.norm(pr - p1m, axis=1) < 3.0))
    print(f"\n[features] Shi-Tomasi corners (max 300): simulated median {np.median(counts):.0f} "
          f"(min {min(counts)}), real EuRoC V1_01 frames median {np.median(real_counts):.0f}")
    print(f"[features] KLT forward-backward success {np.mean(klt_ok) * 100:.1f} % (min "
          f"{min(klt_ok) * 100:.1f} %), median error vs true flow {np.median(klt_err):.3f} px; "
          f"ORB ratio-test matches right {np.mean(orb_good) * 100:.1f} %; occlusion-edge pixels "
          f"per frame median {np.median(edge_frac):.0f}, frames with >= 100: "
          f"{np.mean(np.array(edge_frac) >= 100) * 100:.0f} %")
    assert min(counts) >= 150 and np.median(counts) >= 0.8 * np.median(real_counts)
    assert np.mean(klt_ok) > 0.85
    assert np.median(klt_err) < 0.3
    assert np.mean(orb_good) > 0.8
    assert np.mean(np.array(edge_frac) >= 100) >= 0.5  # occlusion edges in view most of the time
