"""Bad input through the offline runner (scripts/offline), on the simulated rostest sequence:
  - faults mixed into good data (scripts/inject_faults: NaN duplicates, a stamp 1000 s ahead and one
    2 s back, a duplicated stamp, a 0.3 s IMU gap, truncated / zero-size / wrong-encoding images,
    two images out of record order): no filter reset, every good IMU sample fed, and the ATE within
    1.3x of the clean bag's (mean over three fault seeds);
  - a truncated bag and a bag whose middle records are corrupt: a clean error naming the file and the
    position, exit code 1, never a crash; with the corrupt middle, the trajectory up to it is written."""
import json
import os
import re
import shutil
import sys

import pytest

from conftest import ROOT, run_tool

sys.path.insert(0, os.path.join(ROOT, "test", "ros"))
import rostest_support as rs  # noqa: E402

ATE_RATIO_BOUND = 1.3
FAULT_SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def sequence(shared_data):
    return rs.ensure_sim_sequence(print)


def offline(bag, out):
    return run_tool("offline", "--input", bag, "--out", out, "--quiet", check=False)


def summary(r):
    m = re.search(r"IMU: (\d+) fed, (\d+) dropped \((\d+) lone wild stamps\); filter resets: (\d+)", r.stdout)
    assert m, r.stdout + r.stderr
    return {"fed": int(m.group(1)), "dropped": int(m.group(2)), "wild": int(m.group(3)), "resets": int(m.group(4))}


def ate(out, gt):
    r = run_tool("evaluate", "--est", os.path.join(out, "trajectory.tum"), "--gt", gt)
    return float(re.search(r"ATE_RMSE_M=([0-9.eE+-]+)", r.stdout).group(1))


def test_faults_mixed_into_good_data_cost_nothing(sequence, tmp_path):
    bag = os.path.join(sequence, "data.bag")
    gt = os.path.join(sequence, "mav0", "state_groundtruth_estimate0", "data.csv")
    clean = offline(bag, tmp_path / "clean")
    assert clean.returncode == 0, clean.stdout + clean.stderr
    ate_clean = ate(tmp_path / "clean", gt)
    ates = []
    for seed in FAULT_SEEDS:
        faulted = tmp_path / f"faulted{seed}.bag"
        run_tool("inject_faults", "--input", bag, "--out", faulted, "--seed", seed)
        faults = json.load(open(str(faulted) + ".faults.json"))
        r = offline(faulted, tmp_path / f"out{seed}")
        assert r.returncode == 0, r.stdout + r.stderr
        s = summary(r)
        print(f"\n[faulted bag seed {seed}] {s} of {faults['imu_good']} good IMU samples")
        assert s["resets"] == 0, r.stdout + r.stderr
        assert s["fed"] == faults["imu_good"], (s, faults)
        assert s["wild"] == 2, s  # the future and the past stamp
        assert "3 refused or unreadable" in r.stdout, r.stdout  # truncated, zero-size, wrong encoding
        assert "2 images recorded out of stamp order" in r.stdout, r.stdout
        ates.append(ate(tmp_path / f"out{seed}", gt))
    mean = sum(ates) / len(ates)
    print(f"[faulted bag] ATE clean {ate_clean:.4f} m, faulted {', '.join('%.4f' % a for a in ates)} "
          f"(mean {mean:.4f} m, {mean / ate_clean:.2f}x)")
    assert mean <= ATE_RATIO_BOUND * ate_clean, (ate_clean, ates)


def test_truncated_bag_is_a_clean_error(sequence, tmp_path):
    bag = os.path.join(sequence, "data.bag")
    cut = tmp_path / "truncated.bag"
    size = os.path.getsize(bag)
    with open(bag, "rb") as src, open(cut, "wb") as dst:
        dst.write(src.read(int(size * 0.6)))
    r = offline(cut, tmp_path / "out")
    print(f"\n[truncated bag] exit {r.returncode}: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 1, r.stdout + r.stderr
    assert str(cut) in r.stderr, r.stderr
    assert "terminate" not in r.stderr and "Traceback" not in r.stderr


def test_corrupt_middle_keeps_the_trajectory_up_to_it(sequence, tmp_path):
    bag = os.path.join(sequence, "data.bag")
    bad = tmp_path / "corrupt.bag"
    shutil.copy(bag, bad)
    # Break the record headers of the messages in 2 MB from 60 % of the file (each message record
    # header holds the field "op=\x02" after its 4-byte length): the index and the chunk headers stay
    # intact, so the bag opens and the damage is met while reading, as with a disk error.
    data = bytearray(open(bad, "rb").read())
    start, broken = int(len(data) * 0.6), 0
    pos = data.find(b"\x04\x00\x00\x00op=\x02", start)
    while 0 <= pos < start + (2 << 20):
        data[pos:pos + 4] = b"\xff\xff\xff\x7f"
        broken += 1
        pos = data.find(b"\x04\x00\x00\x00op=\x02", pos + 8)
    assert broken > 10, broken
    open(bad, "wb").write(bytes(data))
    r = offline(bad, tmp_path / "out")
    print(f"\n[corrupt bag] exit {r.returncode}: {r.stderr.strip().splitlines()[-1]}")
    assert r.returncode == 1, r.stdout + r.stderr
    assert str(bad) in r.stderr and "unreadable" in r.stderr, r.stderr
    with open(tmp_path / "out" / "trajectory.tum") as f:
        poses = [line for line in f if line.strip() and not line.startswith("#")]
    assert len(poses) > 100, len(poses)  # the still start and some flight before the corrupt part
