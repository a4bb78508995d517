"""The offline runner's two-thread pipeline (front-end of frame k beside the back-end of frame k-1)
gives the serial run's results: the same trajectory to the last digit, on a clean sequence and on
one started in flight (the gyro-bias feedback's lag is what keeps the two threads in step)."""
import filecmp
import os
import re
import sys

import pytest

from conftest import ROOT, run_tool

sys.path.insert(0, os.path.join(ROOT, "test", "ros"))
import rostest_support as rs  # noqa: E402


@pytest.fixture(scope="module")
def sequence(shared_data):
    return rs.ensure_sim_sequence(print)


@pytest.mark.parametrize("start", [[], ["--start-s", "8"]], ids=["still start", "flying start"])
def test_pipelined_run_is_the_serial_run(sequence, tmp_path, start):
    outs = {}
    for mode, extra in (("serial", ["--serial"]), ("pipelined", [])):
        out = tmp_path / mode
        r = run_tool("offline", "--input", sequence, "--out", out, "--quiet", *start, *extra)
        rtf = float(re.search(r"REALTIME_FACTOR=([0-9.]+)", r.stdout).group(1))
        print(f"\n[{mode}{' ' + ' '.join(start) if start else ''}] real-time factor {rtf:.2f}")
        outs[mode] = out
    traj = [os.path.join(outs[m], "trajectory.tum") for m in ("serial", "pipelined")]
    assert os.path.getsize(traj[0]) > 1000
    assert filecmp.cmp(traj[0], traj[1], shallow=False), "pipelined trajectory differs from the serial one"
