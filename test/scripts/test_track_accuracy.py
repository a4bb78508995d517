"""The front-end's tracks measured against the render's geometry (scripts/track_accuracy) on the
cached 20 s V2_01 render: with the anchor refinement they stay on their surface points, without it
they drift. Also checks the tool itself: a track moved by a known offset shows that offset."""
import os
import sys

import numpy as np
import pytest

from conftest import ROOT, run_tool

sys.path.insert(0, os.path.join(ROOT, "test", "ros"))
import rostest_support as rs  # noqa: E402
from mono_msckf_tools.track_accuracy import summarize, track_errors  # noqa: E402


@pytest.fixture(scope="module")
def sequence(shared_data):
    return rs.ensure_sim_sequence(print)


@pytest.fixture(scope="module")
def features(sequence, tmp_path_factory):
    out = {}
    for name, value in (("anchor", "true"), ("klt", "false")):
        d = tmp_path_factory.mktemp(name)
        csv = d / "features.csv"
        run_tool("offline", "--input", sequence, "--out", d, "--quiet", "--features-out", csv,
                 "--set", f"frontend/anchor/enabled={value}")
        out[name] = csv
    return out


@pytest.fixture(scope="module")
def errors(sequence, features):
    return {name: track_errors(sequence, csv) for name, csv in features.items()}


def test_anchored_tracks_stay_on_their_points(errors):
    s = {}
    for name, (rows, n_points, n_tracks) in errors.items():
        s[name] = summarize(rows, ages=(2, 5, 10, 15))
        print(f"\n{name}: {n_tracks} tracks, {n_points} judged, median {s[name]['median_px']:.3f} px, "
              f"p90 {s[name]['p90_px']:.3f} px, mean radial {s[name]['mean_radial_px']:+.4f} px, by age "
              + " ".join(f"{a}: {m:.3f}/{p:.3f}" for a, (m, p, _) in s[name]["by_age"].items()))
        assert n_points > 0.6 * n_tracks, name  # most tracks start on a clean surface point
    a, k = s["anchor"], s["klt"]
    assert a["median_px"] < 0.06 and a["p90_px"] < 0.2
    assert abs(a["mean_radial_px"]) < 0.03  # no drift toward or away from the centre (a focal bias)
    # the drift the refinement removes is there: plain KLT tracks are off by more after 10 frames
    assert a["by_age"][10][0] < 0.5 * k["by_age"][10][0]
    assert a["by_age"][15][1] < 0.5 * k["by_age"][15][1]


def test_a_known_offset_shows_as_that_error(sequence, features, errors, tmp_path):
    """The tool's own check: every observation after the first moved by (0.5, -0.25) px."""
    lines = open(features["anchor"]).read().splitlines()
    seen = set()
    with open(tmp_path / "shifted.csv", "w") as f:
        for line in lines:
            if line.startswith("#"):
                f.write(line + "\n")
                continue
            t, i, u, v, n = line.split(",")
            if i in seen:
                u, v = float(u) + 0.5, float(v) - 0.25
            seen.add(i)
            f.write(f"{t},{i},{u},{v},{n}\n")
    base = errors["anchor"][0]
    shifted, _, _ = track_errors(sequence, tmp_path / "shifted.csv")
    assert len(shifted) == len(base)
    d = shifted[:, 1:3] - base[:, 1:3]
    np.testing.assert_allclose(np.median(d, axis=0), [0.5, -0.25], atol=1e-3)
