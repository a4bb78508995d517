"""The IMU error model: ADIS16448 white noise and bias random walks with the right discrete
sigmas, biases starting at EuRoC's values, and the rotor vibration of the still start (real
EuRoC: accelerometer std 0.4-0.6 m/s^2 while the camera stands still)."""
import numpy as np

from mono_msckf_tools.imu import ImuOptions, synthesize_imu
from mono_msckf_tools.trajectory import make_trajectory


def test_noise_bias_and_vibration_statistics():
    still = 3.0
    traj, _ = make_trajectory("hover_drift", duration_s=120.0, still_s=still)
    opts = ImuOptions()
    t = np.arange(0.0, traj.t_end_s, 1.0 / opts.rate_hz)
    imu = synthesize_imu(traj, t, opts, np.random.default_rng(1), still)
    moving = t > still + 1.0
    ng = (imu["gyro"] - imu["gyro_true"] - imu["bias_gyro"])[moving]
    na = (imu["accel"] - imu["accel_true"] - imu["bias_accel"])[moving]
    sg, sa = ng.std(0), na.std(0)
    eg, ea = opts.gyro_noise * np.sqrt(opts.rate_hz), opts.accel_noise * np.sqrt(opts.rate_hz)
    wg = np.diff(imu["bias_gyro"], axis=0).std(0)
    wa = np.diff(imu["bias_accel"], axis=0).std(0)
    vib = (imu["accel"] - imu["accel_true"] - imu["bias_accel"])[t < still]
    vib_g = (imu["gyro"] - imu["gyro_true"] - imu["bias_gyro"])[t < still]
    p_still = traj.position(t[t < still])
    print(f"\n[imu noise] gyro white {sg.mean():.3e} (expect {eg:.3e}) rad/s, accel white "
          f"{sa.mean():.3e} (expect {ea:.3e}) m/s^2; walk steps gyro {wg.mean():.3e} (expect "
          f"{opts.gyro_walk / np.sqrt(opts.rate_hz):.3e}), accel {wa.mean():.3e} (expect "
          f"{opts.accel_walk / np.sqrt(opts.rate_hz):.3e}); still-start vibration accel std "
          f"{np.round(vib.std(0), 3)} m/s^2, mean {np.round(vib.mean(0), 4)}, gyro std "
          f"{np.round(vib_g.std(0), 4)} rad/s; camera motion while still {np.ptp(p_still, 0).max() * 1e3:.3f} mm")
    assert np.all(np.abs(sg / eg - 1) < 0.05) and np.all(np.abs(sa / ea - 1) < 0.05)
    assert np.all(np.abs(wg / (opts.gyro_walk / np.sqrt(opts.rate_hz)) - 1) < 0.05)
    assert np.all(np.abs(wa / (opts.accel_walk / np.sqrt(opts.rate_hz)) - 1) < 0.05)
    assert np.allclose(imu["bias_gyro"][0], [-0.0022, 0.0207, 0.0758])
    assert np.all(np.abs(imu["bias_accel"][0]) < 0.15)
    vstd = vib.std(0)
    assert np.all(np.abs(vstd / opts.vib_accel_std - 1) < 0.02)
    assert 0.4 <= vstd.max() <= 0.6  # the real EuRoC range
    assert np.all(np.abs(vib.mean(0)) < 0.03), "vibration is zero mean"
    assert np.all(vib_g.std(0) < 0.03), "gyro vibration is small"
    assert np.ptp(p_still, 0).max() < 1e-3, "the camera does not move during the still start"
    # after the start the vibration is gone (default --vibration still)
    late = (t > still + 1.0) & (t < still + 5.0)
    resid = (imu["accel"] - imu["accel_true"] - imu["bias_accel"])[late]
    assert resid.std(0).max() < 3 * ea


def test_no_noise_is_exact():
    traj, _ = make_trajectory("shake", duration_s=5.0, still_s=1.0)
    opts = ImuOptions(noise=False)
    t = np.arange(0.0, traj.t_end_s, 1.0 / opts.rate_hz)
    imu = synthesize_imu(traj, t, opts, np.random.default_rng(1), 1.0)
    assert np.array_equal(imu["gyro"], imu["gyro_true"]) and np.array_equal(imu["accel"], imu["accel_true"])


def test_vibration_has_no_near_dc_alias():
    # A rotor harmonic near the sampling rate aliases to a slow swing of the whole vibration
    # amplitude, which static initialization would take for gravity: 1 s means must stay tiny.
    from mono_msckf_tools.imu import vibration_signal
    t = np.arange(0.0, 20.0, 1.0 / 200.0)
    worst = 0.0
    for seed in range(20):
        v = vibration_signal(t, np.random.default_rng(seed), (0.41, 0.58, 0.20))
        means = v.reshape(20, 200, 3).mean(axis=1)
        worst = max(worst, np.abs(means).max())
    # White broadband part alone: 1 s means of std ~0.02 (max of 1200 ~0.07); a near-DC alias: 0.4.
    assert worst < 0.12, f"1 s mean of the vibration reaches {worst:.3f} m/s^2"
