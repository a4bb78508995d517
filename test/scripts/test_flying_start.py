"""A start in flight through the offline runner (scripts/flying_start_benchmark on the simulated
rostest sequence): `--start-s` drops the first seconds of the recording, the filter must start from
motion within 2 s of data, hand over a state within the issue's bounds (metric scale 5 %, gravity
direction 1 deg, velocity 0.1 m/s) and track the rest of the run within 1.5x the ATE of the static
start over the same span."""
import json
import os

import pytest

from conftest import ROOT, run_tool

import sys

sys.path.insert(0, os.path.join(ROOT, "test", "ros"))
import rostest_support as rs  # noqa: E402


@pytest.fixture(scope="module")
def sequence(shared_data):
    return rs.ensure_sim_sequence(print)


def test_start_in_flight_initializes_from_motion_and_tracks(sequence, tmp_path):
    out = tmp_path / "runs"
    js = tmp_path / "flying.json"
    r = run_tool("flying_start_benchmark", "--out", out, "--starts", "8", "--json", js, sequence)
    print("\n" + r.stdout)
    rows = json.load(open(js))
    assert len(rows) == 1
    row = rows[0]
    log = open(os.path.join(out, os.path.basename(sequence), "start_8", "offline.log")).read()
    assert "start: 8.000 s into the input" in log, log
    assert row["initialized"] and row["method"] == "motion", row
    assert row["success"] and row["delay_s"] <= 2.0, row
    assert row["scale_error_pct"] is not None and row["scale_error_pct"] <= 5.0, row
    assert row["gravity_deg"] <= 1.0, row
    assert row["velocity_m_s"] <= 0.1, row
    assert row["ate_m"] <= 1.5 * row["ate_static_m"], row
    assert len(row["attempts_ms"]) >= 1 and all(a > 0 for a in row["attempts_ms"]), row
