"""The offline runner's two-thread pipeline (front-end of frame k beside the back-end of frame k-1,
each image prepared on the decoding thread) gives the serial run's results: the same trajectory to
the last digit, on a clean sequence and on one started in flight (the gyro-bias feedback's lag is
what keeps the two threads in step), and with OpenCV on one thread (the default) or on all cores."""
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
    modes = (("serial", ["--serial"]), ("pipelined", []), ("pipelined, OpenCV on all cores", ["--opencv-threads", "0"]))
    for mode, extra in modes:
        out = tmp_path / mode.replace(" ", "_").replace(",", "")
        r = run_tool("offline", "--input", sequence, "--out", out, "--quiet", *start, *extra)
        rtf = float(re.search(r"REALTIME_FACTOR=([0-9.]+)", r.stdout).group(1))
        print(f"\n[{mode}{' ' + ' '.join(start) if start else ''}] real-time factor {rtf:.2f}")
        outs[mode] = out
    traj = {m: os.path.join(outs[m], "trajectory.tum") for m, _ in modes}
    assert os.path.getsize(traj["serial"]) > 1000
    for m, _ in modes[1:]:
        assert filecmp.cmp(traj["serial"], traj[m], shallow=False), f"{m} trajectory differs from the serial one"
