"""Shared helpers of the rostest nodes: repository paths, the simulated test sequence, ATE via
scripts/evaluate, odometry recording. Runs under Debian's python3 (rospy), no numpy."""
import math
import os
import subprocess
import threading

ROOT = os.path.realpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
BUILD = os.environ.get("MONO_MSCKF_BUILD", os.path.join(ROOT, "build"))

# A sanitizer build runs the nodelets 10-20x slower (scripts/test.sh --sanitize sets this factor):
# the rostests then play their bags this many times slower and wait this many times longer, so the
# nodelets keep up as on a normal build and every functional check stays as strict.
SLOWDOWN = float(os.environ.get("MONO_MSCKF_TEST_SLOWDOWN") or "1")
if not (SLOWDOWN >= 1.0):
    raise ValueError("MONO_MSCKF_TEST_SLOWDOWN must be a number >= 1, got %r" % os.environ.get("MONO_MSCKF_TEST_SLOWDOWN"))

# The rostest sequence: 20 s of EuRoC V2_01_easy's motion (after 3 s standing still), rendered by
# scripts/simulate with a fixed seed, cached under build/ (regenerated when missing).
SIM_DURATION_S = 20.0
SIM_STILL_S = 3.0
SIM_SEED = 1


def shared_data_dir():
    """$MONO_MSCKF_SHARED_DATA_DIR when set (as for the gtests and pytest), else ../shared/data."""
    return os.path.realpath(os.environ.get("MONO_MSCKF_SHARED_DATA_DIR",
                                           os.path.join(ROOT, "..", "shared", "data")))


def without_preload():
    """The environment minus the sanitizer run's LD_PRELOAD (scripts/test.sh --sanitize), for the
    scripts/ wrappers. Bash and the venv's Python die with SIGSEGV before their first line when
    ThreadSanitizer is preloaded into them. The preload is only for the uninstrumented nodelet manager.
    The offline runner's binary links its sanitizer itself, and TSAN_OPTIONS and ASAN_OPTIONS stay."""
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    return env


def venv_python_env():
    """Environment for the venv's tools (scripts/evaluate, the renderer)."""
    env = without_preload()
    if "MONO_MSCKF_VENV" not in env:
        local = os.path.join(ROOT, ".venv")
        if os.path.isdir(local):
            env["MONO_MSCKF_VENV"] = local
    return env


def ensure_sim_sequence(log):
    """Path of the cached simulated sequence (ASL folder with data.bag), rendering it if needed."""
    out = os.path.join(BUILD, "test_data", "rostest_v2_01_%ds_seed%d" % (int(SIM_DURATION_S), SIM_SEED))
    bag = os.path.join(out, "data.bag")
    if os.path.exists(bag) and os.path.exists(os.path.join(out, "simulation.json")):
        return out
    gt = os.path.join(shared_data_dir(), "euroc_groundtruth", "V2_01_easy.csv")
    log("rendering the test sequence into %s (about a minute, cached afterwards)" % out)
    cmd = [os.path.join(ROOT, "scripts", "simulate"), "--trajectory", gt, "--out", out,
           "--duration", str(SIM_DURATION_S), "--still", str(SIM_STILL_S), "--seed", str(SIM_SEED),
           "--no-progress"]
    subprocess.check_call(cmd, env=venv_python_env())
    return out


def write_tum(path, poses):
    with open(path, "w") as f:
        for t, p, q in poses:
            f.write("%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n" % (t, p[0], p[1], p[2], q[0], q[1], q[2], q[3]))


def read_tum(path):
    poses = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = [float(x) for x in line.split()]
            poses.append((v[0], v[1:4], v[4:8]))
    return poses


def evaluate_ate(est_tum, gt_csv, log):
    """SE(3)-aligned ATE RMSE (m) from scripts/evaluate (last line ATE_RMSE_M=...)."""
    out = subprocess.run([os.path.join(ROOT, "scripts", "evaluate"), "--est", est_tum, "--gt", gt_csv,
                          "--align", "se3"], env=venv_python_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, universal_newlines=True)
    log(out.stdout)
    last = [l for l in out.stdout.splitlines() if l.startswith("ATE_RMSE_M=")]
    if out.returncode != 0 or not last:
        raise RuntimeError("scripts/evaluate failed:\n" + out.stdout)
    return float(last[-1].split("=")[1])


def max_position_difference(a, b, tol_s=1e-4):
    """Largest position difference between poses of a and b with the same stamp, and how many matched."""
    by_t = {}
    for t, p, _ in b:
        by_t[round(t / tol_s)] = p
    worst, n = 0.0, 0
    for t, p, _ in a:
        q = by_t.get(round(t / tol_s))
        if q is None:
            continue
        n += 1
        worst = max(worst, math.sqrt(sum((p[i] - q[i]) ** 2 for i in range(3))))
    return worst, n


class OdomRecorder(object):
    """Collects (t, position, quaternion xyzw) of every odom message; thread-safe."""

    def __init__(self):
        self.lock = threading.Lock()
        self.poses = []
        self.last = None

    def callback(self, msg):
        p = msg.pose.pose.position
        q = msg.pose.pose.orientation
        with self.lock:
            self.poses.append((msg.header.stamp.to_sec(), (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)))
            self.last = msg

    def take(self):
        with self.lock:
            out, self.poses = self.poses, []
            return out

    def count(self):
        with self.lock:
            return len(self.poses)
