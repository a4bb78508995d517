"""A still start seen by a hard camera (scripts/simulate --hard: rotor vibration, 5 ms motion blur,
3 % gain jitter per frame, exposure steps up to 25 %): the filter initializes within 1.0 s of the
first frame (issue 10). The old test on the single largest track displacement (quantile 1.0) is run
on the same data as the counter-check: a few tracks jump under the gain changes and restart it."""
import json
import os
import re

import numpy as np
import pytest

from conftest import SHARED, run_tool

GT = os.path.join(SHARED, "euroc_groundtruth", "V2_01_easy.csv")


@pytest.fixture(scope="module")
def hard_start(shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("hard_start")
    run_tool("simulate", "--trajectory", GT, "--duration", "1", "--still", "2", "--hard", "--seed", "3",
             "--texture-size", "512", "--no-bag", "--no-progress", "--out", out, timeout=900)
    return out


def init_delay(r):
    m = re.search(r"initialized at t = [0-9.]+ s \(([0-9.]+) s after the first image\)", r.stdout)
    return float(m.group(1)) if m else None


def test_gain_sequence_has_the_steps_and_jitter_asked_for():
    from mono_msckf_tools.simulate import gain_sequence
    t = np.arange(0, 60, 0.05)
    g = gain_sequence(t, 0.0, 0.03, 0.25, np.random.default_rng(1))
    levels = gain_sequence(t, 0.0, 0.0, 0.25, np.random.default_rng(1))
    assert np.all(np.abs(levels - 1.0) <= 0.25 + 1e-12)
    steps = np.flatnonzero(np.abs(np.diff(levels)) > 1e-9)
    assert 60 / 4.0 - 1 <= len(steps) <= 60 / 1.5 + 1, len(steps)
    assert t[steps[0] + 1] <= 1.0
    jitter = g / levels - 1.0
    assert 0.025 < np.std(jitter) < 0.035


def test_hard_still_start_initializes_within_one_second(hard_start, tmp_path):
    sim = json.load(open(os.path.join(hard_start, "simulation.json")))
    assert sim["gain_max"] - sim["gain_min"] > 0.1, sim  # an exposure step (the first falls within 1 s)
    r = run_tool("offline", "--input", hard_start, "--out", tmp_path / "q08", "--quiet")
    delay = init_delay(r)
    print(f"\n[hard still start] initialized {delay} s after the first frame "
          f"(gain {sim['gain_min']:.2f}..{sim['gain_max']:.2f})")
    assert delay is not None and delay <= 1.0, r.stdout

    # Counter-check: the single largest displacement (the rule before issue 10) on the same frames.
    r_max = run_tool("offline", "--input", hard_start, "--out", tmp_path / "q10", "--quiet",
                     "--set", "estimator/still_displacement_quantile=1.0")
    delay_max = init_delay(r_max)
    print(f"[hard still start] with the largest displacement instead: {delay_max}")
    assert delay_max is None or delay_max > delay + 0.2
