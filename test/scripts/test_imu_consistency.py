"""Test 1: the simulated IMU is the exact derivative of the ground-truth motion.

Integrates the noise-free imu0/data.csv written by scripts/simulate from the true initial state
with a reference integrator (quintic interpolation of the 200 Hz samples, DOP853 at tight
tolerance) and compares with the written ground truth after 30 s of motion."""
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import make_interp_spline

from conftest import run_tool

from mono_msckf_tools.rotations import quat_mul, quat_normalize, quat_to_rot, rot_angle_deg

G = np.array([0.0, 0.0, -9.81])


def integrate(t, gyro, accel, p0, v0, q0):
    wi = make_interp_spline(t, gyro, k=5)
    fi = make_interp_spline(t, accel, k=5)

    def rhs(tt, x):
        q = x[6:10] / np.linalg.norm(x[6:10])
        R = quat_to_rot(q)
        w = wi(tt)
        dq = 0.5 * quat_mul(q, np.concatenate([[0.0], w]))
        return np.concatenate([x[3:6], R @ fi(tt) + G, dq])

    sol = solve_ivp(rhs, (t[0], t[-1]), np.concatenate([p0, v0, q0]), method="DOP853",
                    rtol=1e-11, atol=1e-12, t_eval=t, max_step=0.05)
    assert sol.success, sol.message
    return sol.y[0:3].T, quat_normalize(sol.y[6:10].T)


@pytest.mark.parametrize("trajectory", ["V1_03_difficult", "shake"])
def test_noise_free_imu_integrates_to_groundtruth(tmp_path, shared_data, small_camera, trajectory):
    src = (os.path.join(shared_data, "euroc_groundtruth", trajectory + ".csv")
           if trajectory.startswith("V") else trajectory)
    out = tmp_path / "seq"
    run_tool("simulate", "--trajectory", src, "--out", out, "--duration", 30, "--still", 3,
             "--no-noise", "--camera", small_camera, "--texture-size", 256, "--no-bag", "--no-progress")
    imu = np.loadtxt(out / "mav0/imu0/data.csv", delimiter=",", comments="#")
    gt = np.loadtxt(out / "mav0/state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    assert np.array_equal(imu[:, 0], gt[:, 0]), "IMU and ground truth share the 200 Hz clock"
    t = (imu[:, 0] - imu[0, 0]) * 1e-9
    assert t[-1] >= 32.9
    p, q = integrate(t, imu[:, 1:4], imu[:, 4:7], gt[0, 1:4], gt[0, 8:11], gt[0, 4:8])
    e_pos = np.linalg.norm(p - gt[:, 1:4], axis=1)
    e_rot = rot_angle_deg(q, gt[:, 4:8])
    path = np.sum(np.linalg.norm(np.diff(gt[:, 1:4], axis=0), axis=1))
    print(f"\n[imu consistency] {trajectory}: {t[-1]:.1f} s, path {path:.1f} m, final position "
          f"error {e_pos[-1] * 1000:.3f} mm (max {e_pos.max() * 1000:.3f} mm), final rotation "
          f"error {e_rot[-1]:.5f} deg (max {e_rot.max():.5f} deg)")
    assert path > 1.0, "the trajectory must actually move"
    assert e_pos.max() < 0.02
    assert e_rot.max() < 0.2
    # noise-free means noise-free: the still start has zero angular rate and 1 g specific force
    still = t < 2.5
    assert np.abs(imu[still, 1:4]).max() < 1e-3
    assert np.abs(np.linalg.norm(imu[still, 4:7], axis=1) - 9.81).max() < 1e-2
