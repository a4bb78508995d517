"""Shared fixtures of the pytest tests of the Python tools (scripts/)."""
import os
import subprocess
import sys

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
SCRIPTS = os.path.join(ROOT, "scripts")
SHARED = os.environ.get("MONO_MSCKF_SHARED_DATA_DIR", os.path.normpath(os.path.join(ROOT, "..", "shared", "data")))
if SCRIPTS not in sys.path:
    sys.path.insert(0, SCRIPTS)


def run_tool(name, *args, check=True, timeout=600):
    """Runs scripts/<name> (the executable wrapper) and returns the CompletedProcess."""
    env = dict(os.environ)
    env.setdefault("MONO_MSCKF_VENV", os.path.dirname(os.path.dirname(sys.executable)))
    r = subprocess.run([os.path.join(SCRIPTS, name)] + [str(a) for a in args], capture_output=True,
                       text=True, env=env, timeout=timeout)
    if check and r.returncode != 0:
        raise AssertionError(f"{name} {' '.join(map(str, args))} failed ({r.returncode}):\n"
                             f"{r.stdout}\n{r.stderr}")
    return r


def small_camera_yaml(path, width=160, height=100, rate=20):
    """EuRoC cam0 scaled to a small resolution (same distortion): fast renders for tests."""
    s = width / 752.0
    fx, fy = 458.654 * s, 457.296 * (height / 480.0)
    cx, cy = (367.215 + 0.5) * s - 0.5, (248.375 + 0.5) * (height / 480.0) - 0.5
    with open(path, "w") as f:
        f.write(f"""%YAML:1.0
sensor_type: camera
comment: small test camera
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
rate_hz: {rate}
resolution: [{width}, {height}]
camera_model: pinhole
intrinsics: [{fx}, {fy}, {cx}, {cy}]
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
""")
    return path


def running_in_ci():
    """True when the environment variable CI is "true" (as CI services set it)."""
    return os.environ.get("CI") == "true"


def skip_or_fail(reason):
    """Skips the test outside CI; under CI=true a missing prerequisite (shared data, the compiled
    render kernel, Debian's python3-rosbag) is a failure, so a CI run cannot pass by skipping."""
    if running_in_ci():
        pytest.fail(f"{reason} (CI=true: a missing prerequisite is a failure, not a skip)", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="session")
def shared_data():
    if not os.path.isdir(SHARED):
        skip_or_fail(f"shared data folder {SHARED} not found")
    return SHARED


@pytest.fixture(scope="session")
def small_camera(tmp_path_factory):
    return small_camera_yaml(str(tmp_path_factory.mktemp("cam") / "cam_small.yaml"))
