"""IMU synthesis: exact specific force and angular rate of the trajectory, plus the ADIS16448
error model (white noise, random-walking biases) and rotor-like vibration during the still start.

The IMU frame is the body frame (EuRoC's imu0 T_BS is the identity). Discrete noise per sample:
white sigma = density * sqrt(rate), bias random-walk step sigma = density / sqrt(rate).

Optional errors a real IMU has and its sensor.yaml does not describe (scripts/simulate
--imu-scale-error-pct, --imu-misalignment-deg, --bias-instability): a per-triad matrix
M = diag(scale) N (N: rows are the unit sensing axes, each tilted from the body axis) applied to the
physical signal, measured = M (true + vibration) + bias + white noise, and a bias random walk
stronger than the written density (walk_factor).
"""
import numpy as np

GRAVITY_W = np.array([0.0, 0.0, -9.81])


class ImuOptions:
    def __init__(self, rate_hz=200.0, gyro_noise=1.6968e-4, gyro_walk=1.9393e-5,
                 accel_noise=2.0e-3, accel_walk=3.0e-3, noise=True,
                 bias_gyro=(-0.0022, 0.0207, 0.0758), bias_accel=(-0.013, 0.103, 0.093),
                 vibration="still", vib_accel_std=(0.41, 0.58, 0.20),
                 vib_gyro_std=(0.015, 0.010, 0.008), gyro_matrix=None, accel_matrix=None,
                 walk_factor=1.0):
        self.rate_hz = float(rate_hz)
        self.gyro_noise, self.gyro_walk = gyro_noise, gyro_walk
        self.accel_noise, self.accel_walk = accel_noise, accel_walk
        self.noise = bool(noise)
        self.bias_gyro = np.array(bias_gyro, float)
        self.bias_accel = np.array(bias_accel, float)
        self.vibration = vibration  # "still", "all" or "off"
        self.vib_accel_std = np.array(vib_accel_std, float)
        self.vib_gyro_std = np.array(vib_gyro_std, float)
        # scale/misalignment matrices of the triads (None: ideal axes) and the true bias random walk
        # as a multiple of gyro_walk/accel_walk (which stay the nominal, written densities)
        self.gyro_matrix = None if gyro_matrix is None else np.array(gyro_matrix, float).reshape(3, 3)
        self.accel_matrix = None if accel_matrix is None else np.array(accel_matrix, float).reshape(3, 3)
        self.walk_factor = float(walk_factor)

    def validate(self):
        if self.rate_hz <= 0:
            return "rate_hz must be > 0"
        if self.vibration not in ("still", "all", "off"):
            return "vibration must be still, all or off"
        for name in ("gyro_noise", "gyro_walk", "accel_noise", "accel_walk"):
            if getattr(self, name) < 0:
                return f"{name} must be >= 0"
        if not (np.isfinite(self.walk_factor) and self.walk_factor >= 0):
            return "walk_factor must be a finite number >= 0"
        return ""


def tilted_axes(rng, tilt_deg):
    """Rows: the three unit sensing axes of a triad, axis i tilted by exactly tilt_deg from body
    axis e_i towards a random direction perpendicular to e_i (three normal draws per axis, made
    whatever tilt_deg is, so that the directions depend on the seed only)."""
    n = np.empty((3, 3))
    tilt = np.radians(tilt_deg)
    for i in range(3):
        e = np.eye(3)[i]
        g = rng.standard_normal(3)
        d = g - g[i] * e
        d /= np.linalg.norm(d)
        n[i] = np.cos(tilt) * e + np.sin(tilt) * d
    return n


def nonorthogonality_deg(axes):
    """90 deg minus the angle between each pair of sensing axes (xy, xz, yz), degrees."""
    return [float(90.0 - np.degrees(np.arccos(np.clip(axes[i] @ axes[j], -1, 1))))
            for i, j in ((0, 1), (0, 2), (1, 2))]


def draw_imu_errors(rng, scale_error_pct, misalignment_deg):
    """Scale factors and misalignment of the gyroscope and accelerometer triads. Per axis the scale
    factor is 1 + u * scale_error_pct / 100 with u uniform in [-1, 1]; every sensing axis is tilted
    by misalignment_deg (tilted_axes). The draws are the same whatever the sizes (they scale the
    same u and directions). Returns (M_gyro, M_accel, truth dict for simulation.json); measured =
    M (true) + bias + noise."""
    u_g = rng.uniform(-1.0, 1.0, 3)
    u_a = rng.uniform(-1.0, 1.0, 3)
    n_g = tilted_axes(rng, misalignment_deg)
    n_a = tilted_axes(rng, misalignment_deg)
    s_g = 1.0 + u_g * scale_error_pct / 100.0
    s_a = 1.0 + u_a * scale_error_pct / 100.0
    m_g = s_g[:, None] * n_g
    m_a = s_a[:, None] * n_a
    truth = {
        "model": "measured = M (true + vibration) + bias + white noise; M = diag(scale) axes",
        "scale_error_pct": float(scale_error_pct), "misalignment_deg": float(misalignment_deg),
        "gyro_scale": s_g.tolist(), "accel_scale": s_a.tolist(),
        "gyro_axes": n_g.tolist(), "accel_axes": n_a.tolist(),
        "gyro_M": m_g.tolist(), "accel_M": m_a.tolist(),
        "gyro_nonorthogonality_deg_xy_xz_yz": nonorthogonality_deg(n_g),
        "accel_nonorthogonality_deg_xy_xz_yz": nonorthogonality_deg(n_a)}
    return m_g, m_a, truth


MIN_ALIAS_HZ = 15.0


def rotor_frequency(rng, rate_hz):
    """A rotor harmonic in 50-200 Hz whose alias at the IMU rate stays >= MIN_ALIAS_HZ away from 0 Hz.
    A harmonic within a few Hz of the sampling rate would alias to a slow swing of the full vibration
    amplitude (0.4 m/s^2): a fake acceleration that a real IMU's anti-alias filter removes and that
    static initialization would take for gravity."""
    while True:
        f = rng.uniform(50.0, 200.0)
        if abs(f - rate_hz * round(f / rate_hz)) >= MIN_ALIAS_HZ:
            return f


def vibration_signal(t, rng, std, n_lines=5, norm_mask=None, rate_hz=200.0):
    """Zero-mean rotor-like vibration (N,3): sinusoids of 50-200 Hz rotor harmonics (aliased by
    the sampling, as in a real IMU, but never to near-DC: see rotor_frequency), slowly
    amplitude-modulated, plus broadband noise; scaled to the per-axis std over norm_mask (default:
    all samples)."""
    out = np.zeros((len(t), 3))
    m = np.ones(len(t), bool) if norm_mask is None or not np.any(norm_mask) else norm_mask
    for a in range(3):
        sig = np.zeros(len(t))
        for _ in range(n_lines):
            f = rotor_frequency(rng, rate_hz)
            ph = rng.uniform(0, 2 * np.pi)
            mod = 1.0 + 0.3 * np.sin(2 * np.pi * rng.uniform(0.2, 1.0) * t + rng.uniform(0, 6.3))
            sig += rng.uniform(0.5, 1.0) * mod * np.sin(2 * np.pi * f * t + ph)
        sig /= sig[m].std() + 1e-12
        sig = 0.85 * sig + 0.53 * rng.standard_normal(len(t))  # ~unit variance overall
        out[:, a] = std[a] * sig / (sig[m].std() + 1e-12)
    return out


def synthesize_imu(traj, t_s, options, rng, still_s):
    """IMU samples at times t_s (relative seconds). Returns dict with gyro, accel (measured),
    true gyro/accel, the bias trajectories and the vibration (all (N,3))."""
    q = traj.quaternion(t_s)
    from .rotations import quat_to_rot
    R = quat_to_rot(q)
    a_w = traj.acceleration(t_s)
    f_b = np.einsum("nji,nj->ni", R, a_w - GRAVITY_W)  # R^T (a - g)
    w_b = traj.gyro(t_s)
    n = len(t_s)
    rate = options.rate_hz
    if options.noise:
        # walk_factor 1 multiplies by 1.0 exactly: the same numbers as without the option
        gyro_walk = options.gyro_walk * options.walk_factor
        accel_walk = options.accel_walk * options.walk_factor
        bg = options.bias_gyro + np.cumsum(
            np.vstack([np.zeros(3), rng.standard_normal((n - 1, 3))]) * gyro_walk / np.sqrt(rate), 0)
        ba = options.bias_accel + np.cumsum(
            np.vstack([np.zeros(3), rng.standard_normal((n - 1, 3))]) * accel_walk / np.sqrt(rate), 0)
        ng = rng.standard_normal((n, 3)) * options.gyro_noise * np.sqrt(rate)
        na = rng.standard_normal((n, 3)) * options.accel_noise * np.sqrt(rate)
    else:
        bg = np.zeros((n, 3))
        ba = np.zeros((n, 3))
        ng = np.zeros((n, 3))
        na = np.zeros((n, 3))
    vib_a = np.zeros((n, 3))
    vib_g = np.zeros((n, 3))
    if options.noise and options.vibration != "off":
        mask = (t_s < still_s) if options.vibration == "still" else None
        vib_a = vibration_signal(t_s, rng, options.vib_accel_std, norm_mask=mask, rate_hz=rate)
        vib_g = vibration_signal(t_s, rng, options.vib_gyro_std, norm_mask=mask, rate_hz=rate)
        if options.vibration == "still":
            # full strength while still, fading out over 0.5 s as the motion starts
            x = np.clip((t_s - still_s) / 0.5, 0.0, 1.0)
            env = 1.0 - (3 * x ** 2 - 2 * x ** 3)
            vib_a *= env[:, None]
            vib_g *= env[:, None]
    if options.gyro_matrix is None:  # ideal axes: the expression (and its rounding) as before
        gyro = w_b + bg + ng + vib_g
    else:
        gyro = (w_b + vib_g) @ options.gyro_matrix.T + bg + ng
    if options.accel_matrix is None:
        accel = f_b + ba + na + vib_a
    else:
        accel = (f_b + vib_a) @ options.accel_matrix.T + ba + na
    return {"gyro": gyro, "accel": accel,
            "gyro_true": w_b, "accel_true": f_b, "bias_gyro": bg, "bias_accel": ba,
            "quat": q, "R": R}
