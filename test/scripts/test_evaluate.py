"""Test 4: scripts/evaluate. A ground truth moved by a random rigid (or similarity) transform
gives ATE ~ 0; a known added error gives the known ATE; a known scale error gives the known RPE;
time offsets, jitter and missing poses are handled by the association."""
import json
import os

import numpy as np
import pytest

from conftest import run_tool

from mono_msckf_tools.evaluate import evaluate
from mono_msckf_tools.rotations import quat_exp, quat_mul, quat_to_rot, rot_to_quat

GT_NAME = "V2_01_easy"


def load_gt(shared_data, step=4):
    g = np.loadtxt(os.path.join(shared_data, "euroc_groundtruth", GT_NAME + ".csv"), delimiter=",",
                   comments="#")[::step]
    return g[:, 0] * 1e-9, g[:, 1:4], g[:, 4:8]


def write_tum(path, t, p, q):
    with open(path, "w") as f:
        f.write("# t x y z qx qy qz qw\n")
        for ti, pi, qi in zip(t, p, q):
            f.write(f"{ti:.9f} {pi[0]:.9f} {pi[1]:.9f} {pi[2]:.9f} {qi[1]:.9f} {qi[2]:.9f} {qi[3]:.9f} {qi[0]:.9f}\n")


def write_euroc(path, t, p, q):
    with open(path, "w") as f:
        f.write("#timestamp [ns], x, y, z, qw, qx, qy, qz\n")
        for ti, pi, qi in zip(t, p, q):
            f.write(f"{int(round(ti * 1e9))}," + ",".join(f"{v:.9f}" for v in [*pi, *qi]) + "\n")


def transform(p, q, R, t, s=1.0):
    return s * p @ R.T + t, quat_mul(rot_to_quat(R), q)


def random_rotation(rng, yaw_only=False):
    if yaw_only:
        return quat_to_rot(quat_exp(np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])))
    return quat_to_rot(quat_exp(rng.normal(size=3) * 1.5))


@pytest.fixture(scope="module")
def gt_file(shared_data, tmp_path_factory):
    t, p, q = load_gt(shared_data)
    path = tmp_path_factory.mktemp("ev") / "gt.csv"
    write_euroc(path, t, p, q)
    return path, (t, p, q)


@pytest.mark.parametrize("mode", ["se3", "posyaw", "sim3"])
def test_transformed_groundtruth_gives_zero_ate(gt_file, tmp_path, mode):
    path, (t, p, q) = gt_file
    rng = np.random.default_rng(11)
    R = random_rotation(rng, yaw_only=(mode == "posyaw"))
    s = 1.7 if mode == "sim3" else 1.0
    pe, qe = transform(p, q, R, rng.normal(size=3) * 5, s)
    est = tmp_path / "est.tum"
    write_tum(est, t, pe, qe)
    res, _ = evaluate(str(est), str(path), mode)
    print(f"\n[evaluate] random {mode} transform: ATE {res['ate_pos_m']['rmse']:.2e} m, "
          f"{res['ate_rot_deg']['rmse']:.2e} deg, path {res['path_length_m']:.1f} m")
    assert res["poses_matched"] == len(t)
    assert res["ate_pos_m"]["rmse"] < 1e-6
    assert res["ate_rot_deg"]["rmse"] < 1e-4
    if mode == "sim3":
        assert abs(res["scale"] - 1.0 / s) < 1e-7
    for v in res["rpe"].values():
        assert v["trans_m"]["rmse"] < 1e-6


def test_se3_alignment_does_not_absorb_scale(gt_file, tmp_path):
    path, (t, p, q) = gt_file
    est = tmp_path / "est.tum"
    write_tum(est, t, *transform(p, q, np.eye(3), np.zeros(3), 1.1))
    assert evaluate(str(est), str(path), "se3")[0]["ate_pos_m"]["rmse"] > 0.05
    assert evaluate(str(est), str(path), "sim3")[0]["ate_pos_m"]["rmse"] < 1e-6


def test_known_error_gives_known_ate_and_rpe(gt_file, tmp_path):
    path, (t, p, q) = gt_file
    r = 0.05
    # +-5 cm along z, alternating: no rigid motion can take it away
    sign = np.where(np.arange(len(t)) % 2 == 0, 1.0, -1.0)
    pe = p + np.outer(sign, [0.0, 0.0, r])
    est = tmp_path / "est.csv"
    write_euroc(est, t, pe, q)  # EuRoC CSV estimate, this time
    r_cli = run_tool("evaluate", "--est", est, "--gt", path, "--json", tmp_path / "r.json",
                     "--plots", tmp_path / "plots")
    last = r_cli.stdout.strip().splitlines()[-1]
    assert last.startswith("ATE_RMSE_M=")
    ate = float(last.split("=")[1])
    res = json.load(open(tmp_path / "r.json"))
    print(f"\n[evaluate] known +-{r} m error: ATE {ate:.5f} m (mean {res['ate_pos_m']['mean']:.5f})")
    assert abs(ate - r) < 0.002
    assert abs(res["ate_pos_m"]["max"] - r) < 0.003
    assert res["ate_rot_deg"]["rmse"] < 0.01  # the alignment tilts by ~r^2/extent only
    for f in ("top_view.png", "side_view.png", "error_over_time.png"):
        assert os.path.getsize(tmp_path / "plots" / f) > 10000
    # on a (nearly) straight 50 m line with a slowly turning yaw, a 1 % scale error is 1 % RPE at every length
    tl = np.arange(0.0, 50.0, 0.01)
    pl = np.stack([tl, 0.0 * tl, 1.5 + 0.05 * np.sin(2 * np.pi * tl / 5)], 1)  # not collinear
    ql = quat_exp(np.stack([0 * tl, 0 * tl, 0.05 * tl], 1))
    gl = tmp_path / "line.csv"
    write_euroc(gl, tl, pl, ql)
    write_tum(est, tl, pl[0] + 1.01 * (pl - pl[0]), ql)
    res, _ = evaluate(str(est), str(gl), "se3")
    rpe = {float(k): v for k, v in res["rpe"].items()}
    print(f"[evaluate] 1 % scale error on a 50 m line: RPE % at {sorted(rpe)} m: "
          f"{[round(v['trans_pct'], 4) for _, v in sorted(rpe.items())]}")
    assert sorted(rpe) == [7.0, 14.0, 21.0, 28.0, 35.0]
    for d, v in rpe.items():
        assert abs(v["trans_pct"] - 1.0) < 0.01
        assert v["rot_deg"]["max"] < 1e-4
    # lengths longer than the path are skipped
    short = tmp_path / "short.tum"
    write_tum(short, tl[:2000], pl[:2000], ql[:2000])  # 20 m
    res, _ = evaluate(str(short), str(gl), "se3")
    assert sorted(float(k) for k in res["rpe"]) == [7.0, 14.0]


def test_association_offsets_jitter_and_missing_poses(gt_file, tmp_path):
    path, (t, p, q) = gt_file
    rng = np.random.default_rng(5)
    keep = rng.random(len(t)) > 0.3
    keep[(t > t[0] + 20) & (t < t[0] + 30)] = False  # a 10 s hole
    n_keep = int(keep.sum())
    # jitter up to 5 ms (ground truth here at 50 Hz: the nearest pose is still the right one)
    tj = t[keep] + rng.uniform(-0.005, 0.005, n_keep)
    est = tmp_path / "est.tum"
    write_tum(est, tj, p[keep], q[keep])
    res, _ = evaluate(str(est), str(path))
    assert res["poses_matched"] == n_keep and res["ate_pos_m"]["rmse"] < 1e-6
    # a 0.5 s clock offset associates the wrong poses; --t-offset corrects it
    write_tum(est, t[keep] + 0.5, p[keep], q[keep])
    off = run_tool("evaluate", "--est", est, "--gt", path)
    ate_off = float(off.stdout.strip().splitlines()[-1].split("=")[1])
    ok = run_tool("evaluate", "--est", est, "--gt", path, "--t-offset", -0.5)
    ate_ok = float(ok.stdout.strip().splitlines()[-1].split("=")[1])
    assert ate_off > 0.05 and ate_ok < 1e-6
    # another clock altogether (no stamp within 0.02 s): a clear error, ATE_RMSE_M=nan
    write_tum(est, t[keep] + 1000.0, p[keep], q[keep])
    bad = run_tool("evaluate", "--est", est, "--gt", path, check=False)
    assert bad.returncode == 2 and "match" in bad.stderr and str(est) in bad.stderr
    assert bad.stdout.strip().splitlines()[-1] == "ATE_RMSE_M=nan"
    # stamps 8 ms from the nearest ground truth: kept at --max-diff 0.02, dropped at 0.005
    write_tum(est, t[:300] + 0.008, p[:300], q[:300])
    assert evaluate(str(est), str(path), max_diff=0.02)[0]["poses_matched"] == 300
    with pytest.raises(Exception, match="match"):
        evaluate(str(est), str(path), max_diff=0.005)
    print(f"\n[evaluate] association: {n_keep}/{len(t)} poses kept with jitter -> {n_keep} matched; "
          f"0.5 s offset ATE {ate_off:.3f} m, with --t-offset {ate_ok:.1e} m")


def test_all_tools_print_help():
    for tool in ("simulate", "evaluate", "euroc_to_bag"):
        r = run_tool(tool, "--help")
        assert "usage:" in r.stdout
