"""Test 5: bad input gives a clear error naming the file and the line, and a non-zero exit
(never a traceback): malformed CSVs, a trajectory with a gap, an unknown camera model."""
import os

import numpy as np
import pytest

from conftest import run_tool, small_camera_yaml


def gt_rows(shared_data, n=400):
    with open(os.path.join(shared_data, "euroc_groundtruth", "V1_02_medium.csv")) as f:
        lines = f.read().splitlines()
    return lines[0], lines[1:n + 1]


def check_error(r, path, line):
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    expect = f"{path}:{line}:" if line is not None else f"{path}:"
    assert expect in r.stderr, r.stderr
    print(f"\n[bad input] {r.stderr.strip()}")


def test_malformed_groundtruth_csv(tmp_path, shared_data):
    head, rows = gt_rows(shared_data)
    rows[41] = rows[41].replace(",", ",x", 1)  # a non-number on file line 43 (1 header line)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([head] + rows) + "\n")
    r = run_tool("simulate", "--trajectory", bad, "--out", tmp_path / "o", check=False)
    check_error(r, bad, 43)
    rows2 = list(gt_rows(shared_data)[1])
    rows2[9] = ",".join(rows2[9].split(",")[:5])  # too few columns on line 11
    bad.write_text("\n".join([head] + rows2) + "\n")
    check_error(run_tool("simulate", "--trajectory", bad, "--out", tmp_path / "o", check=False), bad, 11)


def test_trajectory_with_gap(tmp_path, shared_data):
    head, rows = gt_rows(shared_data)
    rows = rows[:100] + rows[180:]  # 0.4 s missing after data row 100 -> file line 102
    bad = tmp_path / "gap.csv"
    bad.write_text("\n".join([head] + rows) + "\n")
    r = run_tool("simulate", "--trajectory", bad, "--out", tmp_path / "o", check=False)
    check_error(r, bad, 102)
    assert "gap" in r.stderr


def test_non_increasing_time_and_bad_quaternion(tmp_path, shared_data):
    head, rows = gt_rows(shared_data)
    rows[20], rows[21] = rows[21], rows[20]
    bad = tmp_path / "order.csv"
    bad.write_text("\n".join([head] + rows) + "\n")
    check_error(run_tool("simulate", "--trajectory", bad, "--out", tmp_path / "o", check=False), bad, 23)
    head, rows = gt_rows(shared_data)
    parts = rows[5].split(",")
    parts[4] = "3.0"  # quaternion w: norm far from 1 on line 7
    rows[5] = ",".join(parts)
    bad.write_text("\n".join([head] + rows) + "\n")
    check_error(run_tool("simulate", "--trajectory", bad, "--out", tmp_path / "o", check=False), bad, 7)


def test_unknown_camera_model(tmp_path):
    cam = small_camera_yaml(tmp_path / "cam.yaml")
    text = open(cam).read().replace("camera_model: pinhole", "camera_model: omni")
    open(cam, "w").write(text)
    line = text.splitlines().index("camera_model: omni") + 1
    r = run_tool("simulate", "--trajectory", "figure8", "--duration", 2, "--out", tmp_path / "o",
                 "--camera", cam, check=False)
    check_error(r, cam, line)
    assert "omni" in r.stderr
    text = open(small_camera_yaml(cam)).read().replace("radial-tangential", "rational-polynomial")
    open(cam, "w").write(text)
    line = [i for i, l in enumerate(text.splitlines(), 1) if l.startswith("distortion_model")][0]
    check_error(run_tool("simulate", "--trajectory", "figure8", "--duration", 2, "--out",
                         tmp_path / "o", "--camera", cam, check=False), cam, line)
    text = open(small_camera_yaml(cam)).read().replace("intrinsics: [", "intrinsics: [1.0, ")
    open(cam, "w").write(text)
    line = [i for i, l in enumerate(text.splitlines(), 1) if l.startswith("intrinsics")][0]
    check_error(run_tool("simulate", "--trajectory", "figure8", "--duration", 2, "--out",
                         tmp_path / "o", "--camera", cam, check=False), cam, line)


def test_unknown_builtin_and_missing_file(tmp_path):
    r = run_tool("simulate", "--trajectory", "loop_the_loop", "--out", tmp_path / "o", check=False)
    assert r.returncode == 2 and "figure8" in r.stderr and "Traceback" not in r.stderr
    r = run_tool("simulate", "--trajectory", "figure8", "--out", tmp_path / "o",
                 "--camera", tmp_path / "nope.yaml", check=False)
    check_error(r, tmp_path / "nope.yaml", None)


def test_malformed_estimate_for_evaluate(tmp_path, shared_data):
    gt = os.path.join(shared_data, "euroc_groundtruth", "V2_01_easy.csv")
    est = tmp_path / "est.tum"
    est.write_text("# tum\n1403715523.912 1 2 3 0 0 0 1\n1403715523.962 1 2 3 0 0 1\n")
    r = run_tool("evaluate", "--est", est, "--gt", gt, check=False)
    check_error(r, est, 3)
    assert r.stdout.strip().splitlines()[-1] == "ATE_RMSE_M=nan"
    est.write_text("1403715523.912 1 2 3 0 0 0 1\n1403715523.962 1 2 abc 0 0 0 1\n")
    check_error(run_tool("evaluate", "--est", est, "--gt", gt, check=False), est, 2)
    est.write_text("1403715523.912 1 2 3 0 0 0 1\n1403715523.962 1 2 3 0 0 0 1\n")
    bad_gt = tmp_path / "gt.csv"
    bad_gt.write_text("#t,x\n1403715523912000000,1,2,3,1,0,0,0\n1403715523917000000,1,2,3,1,0,0\n")
    check_error(run_tool("evaluate", "--est", est, "--gt", bad_gt, check=False), bad_gt, 3)


def test_euroc_to_bag_bad_folder(tmp_path):
    r = run_tool("euroc_to_bag", tmp_path, tmp_path / "x.bag", check=False)
    assert r.returncode == 2 and str(tmp_path) in r.stderr and "mav0" in r.stderr
    mav = tmp_path / "mav0"
    (mav / "cam0").mkdir(parents=True)
    (mav / "imu0").mkdir()
    (mav / "cam0" / "data.csv").write_text("#timestamp [ns],filename\n1,1.png\n")
    (mav / "imu0" / "data.csv").write_text("#h\n1,0,0,0,0,0,9.8\n2,0,0,0,0,0\n")
    r = run_tool("euroc_to_bag", tmp_path, tmp_path / "x.bag", check=False)
    check_error(r, mav / "imu0" / "data.csv", 3)
