"""scripts/simulate --realistic, --calib-error, --imu-scale-error-pct, --imu-misalignment-deg,
--bias-instability: errors of a real system that the written sensor.yaml files do not describe.

The images are rendered with a perturbed camera (intrinsics, camera-IMU rotation and translation)
and the IMU readings are made by scale/misalignment matrices and a faster bias random walk, while
cam0/sensor.yaml and imu0/sensor.yaml keep the nominal values the filter is given; the truth is in
simulation.json (and cam0/sensor_true.yaml). Checked here, all with the same seed as a default run:
  (a) both sensor.yaml files are byte-identical to the default run's;
  (b) simulation.json holds true values that match the options;
  (c) the IMU readings differ from the default run's exactly as measured = M (true + vibration)
      + bias + noise says (same noise draws), the biases walk exactly 3x as far;
  (d) the images move as the true calibration says: a noise-free default frame warped through the
      true intrinsics and rotation reproduces the miscalibrated frame, best at zero extra shift;
  (e) the error options at neutral values give byte-identical output to the default run.
"""
import json
import os

import cv2
import numpy as np
import pytest

from conftest import run_tool

from mono_msckf_tools.camera import CameraModel, load_camera_yaml

COMMON = ("--trajectory", "circle_yaw", "--duration", 2, "--still", 0.5, "--seed", 11,
          "--texture-size", 256, "--no-progress")
NEUTRAL = ("--realistic", "--bias-instability", "--intrinsics-error-pct", 0, "--extrinsic-rot-error-deg", 0,
           "--extrinsic-trans-error-mm", 0, "--imu-scale-error-pct", 0, "--imu-misalignment-deg", 0,
           "--bias-walk-factor", 1)
CLEAN_CALIB = ("--intrinsics-error-pct", 2, "--extrinsic-rot-error-deg", 0.5)


@pytest.fixture(scope="module")
def runs(tmp_path_factory, small_camera):
    base = tmp_path_factory.mktemp("realistic")
    out = {}
    for name, extra in (("default", ()), ("realistic", ("--realistic", "--bias-instability")),
                        ("neutral", NEUTRAL), ("clean", ("--image-noise", 0, "--no-bag")),
                        ("clean_calib", ("--image-noise", 0, "--no-bag") + CLEAN_CALIB)):
        out[name] = base / name
        run_tool("simulate", *COMMON, "--camera", small_camera, "--out", out[name], *extra)
    return out


def sim_json(seq):
    with open(seq / "simulation.json") as f:
        return json.load(f)


def rot_angle_deg(R):
    return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def all_files(seq):
    return sorted(os.path.relpath(os.path.join(d, f), seq) for d, _, fs in os.walk(seq) for f in fs)


def images(seq):
    d = seq / "mav0/cam0/data"
    return [cv2.imread(str(d / f), cv2.IMREAD_UNCHANGED).astype(np.float32) for f in sorted(os.listdir(d))]


def test_sensor_yaml_files_are_the_nominal_ones(runs):
    d, r = runs["default"], runs["realistic"]
    for rel in ("mav0/cam0/sensor.yaml", "mav0/imu0/sensor.yaml"):
        assert (d / rel).read_bytes() == (r / rel).read_bytes(), rel
    # the same stamps, trajectory and scene: only the sensors' errors differ
    for rel in ("mav0/cam0/data.csv",):
        assert (d / rel).read_bytes() == (r / rel).read_bytes(), rel
    gt_d = np.loadtxt(d / "mav0/state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    gt_r = np.loadtxt(r / "mav0/state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    assert np.array_equal(gt_d[:, :11], gt_r[:, :11])  # t, p, q, v
    assert sim_json(d)["scene"] == sim_json(r)["scene"]
    # the truth file is beside sensor.yaml only with calibration error, OpenCV's header first
    assert not (d / "mav0/cam0/sensor_true.yaml").exists()
    assert (r / "mav0/cam0/sensor_true.yaml").read_text().startswith("%YAML:1.0\n")


def test_simulation_json_holds_the_true_calibration(runs, small_camera):
    s = sim_json(runs["realistic"])
    c = s["camera_calibration_error"]
    assert (c["intrinsics_error_pct"], c["extrinsic_rot_error_deg"], c["extrinsic_trans_error_mm"]) == (0.5, 0.3, 5.0)
    nom = load_camera_yaml(runs["realistic"] / "mav0/cam0/sensor.yaml")
    assert np.allclose(c["nominal"]["intrinsics"], [nom.fx, nom.fy, nom.cx, nom.cy], rtol=1e-6)
    assert np.allclose(c["nominal"]["T_BS"], nom.T_BS, atol=1e-11)
    fx, fy, cx, cy = c["true"]["intrinsics"]
    fx0, fy0, cx0, cy0 = c["nominal"]["intrinsics"]  # full precision (sensor.yaml prints 6 digits)
    pp = 0.5 / 0.5 * fx0 / 458.654  # (1.2, -0.8) px per 0.5 % at EuRoC's focal length
    assert fx == pytest.approx(fx0 * 1.005, rel=1e-12) and fy == pytest.approx(fy0 * 0.99625, rel=1e-12)
    assert cx - cx0 == pytest.approx(1.2 * pp, abs=1e-9) and cy - cy0 == pytest.approx(-0.8 * pp, abs=1e-9)
    assert c["principal_point_shift_px"] == pytest.approx([1.2 * pp, -0.8 * pp], abs=1e-12)
    assert c["true"]["distortion"] == pytest.approx(list(nom.dist)) and c["true"]["resolution"] == [nom.width, nom.height]
    T_true, T_nom = np.array(c["true"]["T_BS"]), nom.T_BS
    R_delta = T_nom[:3, :3].T @ T_true[:3, :3]
    assert rot_angle_deg(R_delta) == pytest.approx(0.3, abs=1e-6)
    # about the seeded axis (camera frame): R_delta's own axis
    w = np.array([R_delta[2, 1] - R_delta[1, 2], R_delta[0, 2] - R_delta[2, 0], R_delta[1, 0] - R_delta[0, 1]])
    assert np.allclose(w / np.linalg.norm(w), c["rot_axis_cam"], atol=1e-6)
    assert np.linalg.norm(T_true[:3, 3] - T_nom[:3, 3]) * 1e3 == pytest.approx(5.0, abs=1e-6)
    assert np.allclose(T_true[3], [0, 0, 0, 1])
    # sensor_true.yaml says the same (to its printed precision)
    true_yaml = load_camera_yaml(runs["realistic"] / c["true_sensor_yaml"])
    assert np.allclose([true_yaml.fx, true_yaml.fy, true_yaml.cx, true_yaml.cy], c["true"]["intrinsics"], rtol=1e-5)
    assert np.allclose(true_yaml.T_BS, T_true, atol=1e-9)
    # the seeded axis and direction are a property of the seed, not of the sizes
    cc = sim_json(runs["clean_calib"])["camera_calibration_error"]
    assert cc["rot_axis_cam"] == c["rot_axis_cam"] and cc["extrinsic_trans_error_mm"] == 0.0
    assert np.allclose(np.array(cc["true"]["T_BS"])[:3, 3], T_nom[:3, 3], atol=1e-15)


def test_simulation_json_holds_the_true_imu_errors(runs):
    s = sim_json(runs["realistic"])
    e = s["imu_errors"]
    assert e["scale_error_pct"] == 0.2 and e["misalignment_deg"] == 0.07
    for triad in ("gyro", "accel"):
        scale = np.array(e[f"{triad}_scale"])
        axes = np.array(e[f"{triad}_axes"])
        assert np.all(np.abs(scale - 1) <= 0.002) and np.any(np.abs(scale - 1) > 2e-4)
        assert np.allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-14)
        # every sensing axis is tilted by exactly 0.07 deg from its body axis
        assert np.allclose(np.degrees(np.arccos(np.diag(axes))), 0.07, atol=1e-6)
        assert np.allclose(e[f"{triad}_M"], scale[:, None] * axes, atol=1e-15)
        nonorth = np.array(e[f"{triad}_nonorthogonality_deg_xy_xz_yz"])
        assert np.all(np.abs(nonorth) <= 0.14 + 1e-9) and np.abs(nonorth).max() > 0.005
    b = s["bias_instability"]
    assert b["walk_factor"] == 3.0
    assert b["true_gyro_random_walk"] == pytest.approx(3 * 1.9393e-5)
    assert b["true_accel_random_walk"] == pytest.approx(3 * 3.0e-3)
    assert (b["written_gyro_random_walk"], b["written_accel_random_walk"]) == (1.9393e-5, 3.0e-3)
    d = sim_json(runs["default"])
    assert not {"camera_calibration_error", "imu_errors", "bias_instability"} & set(d)


def test_imu_readings_follow_the_scale_misalignment_model(runs):
    e = sim_json(runs["realistic"])["imu_errors"]
    imu_d = np.loadtxt(runs["default"] / "mav0/imu0/data.csv", delimiter=",", comments="#")
    imu_r = np.loadtxt(runs["realistic"] / "mav0/imu0/data.csv", delimiter=",", comments="#")
    gt_d = np.loadtxt(runs["default"] / "mav0/state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    gt_r = np.loadtxt(runs["realistic"] / "mav0/state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    assert np.array_equal(imu_d[:, 0], imu_r[:, 0]) and len(imu_d) > 400
    # biases: the same random-walk draws, 3x the steps (streams not shifted by the options)
    b0 = gt_d[0, 11:17]
    assert np.array_equal(gt_r[0, 11:17], b0)
    assert np.allclose(gt_r[:, 11:17] - b0, 3.0 * (gt_d[:, 11:17] - b0), atol=3e-9)
    assert np.abs(gt_d[:, 11:17] - b0).max() > 1e-5  # the walk is there to scale
    # X = default reading - its bias = true + vibration + n; Y = realistic reading - its bias =
    # M (true + vibration) + n with the same n: Y - M X = (I - M) n, tiny next to (M - I) X
    for cols, key, tol in ((slice(1, 4), "gyro_M", 5e-5), (slice(4, 7), "accel_M", 6e-4)):
        bias = slice(cols.start + 10, cols.stop + 10)
        X = imu_d[:, cols] - gt_d[:, bias]
        Y = imu_r[:, cols] - gt_r[:, bias]
        M = np.array(e[key])
        assert np.abs(Y - X @ M.T).max() < tol, key
        assert np.abs(Y - X).max() > 10 * tol, key  # the error is really in the data
        # and the data alone say M: least squares over still start and motion (biased a little
        # towards I where an axis turns little: the noise in X)
        M_fit = np.linalg.lstsq(X, Y, rcond=None)[0].T
        assert np.abs(M_fit - M).max() < 0.2 * np.abs(M - np.eye(3)).max(), (key, M_fit - M)
    # the still start alone gives the accelerometer's scale on gravity (|M g| != 9.81)
    still = (imu_d[:, 0] - imu_d[0, 0]) * 1e-9 < 0.4
    g_d = (imu_d[still, 4:7] - gt_d[still, 14:17]).mean(0)
    g_r = (imu_r[still, 4:7] - gt_r[still, 14:17]).mean(0)
    M_a = np.array(e["accel_M"])
    assert np.allclose(g_r, M_a @ g_d, atol=2e-4)
    assert np.linalg.norm(g_r - g_d) > 2e-3  # 10x the tolerance: the still start shows the error


def warp_maps(true, nominal, R_nc):
    """Pixel of the nominal camera seeing what each pixel of the true camera sees, for a rotation
    R_nc (true camera frame -> nominal camera frame) and the same centre."""
    u, v = np.meshgrid(np.arange(true.width, dtype=float), np.arange(true.height, dtype=float))
    xy = true.undistort(np.stack([(u.ravel() - true.cx) / true.fx, (v.ravel() - true.cy) / true.fy], 1))
    uv = nominal.project(np.concatenate([xy, np.ones((len(xy), 1))], 1) @ R_nc.T)
    return (uv[:, 0].reshape(u.shape).astype(np.float32), uv[:, 1].reshape(u.shape).astype(np.float32))


def test_images_move_as_the_true_calibration_says(runs):
    # a real default run's frames differ from the miscalibrated ones
    img_d, img_r = images(runs["default"]), images(runs["realistic"])
    assert len(img_d) == len(img_r) > 40
    assert min(np.mean(np.abs(a - b)) for a, b in zip(img_d, img_r)) > 2.0
    # noise-free frames, intrinsics 2 % and 0.5 deg rotation (no translation: no parallax)
    c = sim_json(runs["clean_calib"])["camera_calibration_error"]
    nominal = load_camera_yaml(runs["clean"] / "mav0/cam0/sensor.yaml")
    fx, fy, cx, cy = c["true"]["intrinsics"]
    T_true = np.array(c["true"]["T_BS"])
    true = CameraModel(nominal.width, nominal.height, fx, fy, cx, cy, nominal.dist_model, nominal.dist, T_true)
    R_nc = nominal.T_BS[:3, :3].T @ T_true[:3, :3]
    mx, my = warp_maps(true, nominal, R_nc)
    # the same with the principal-point shift of the wrong sign
    wrong = CameraModel(true.width, true.height, fx, fy, 2 * nominal.cx - cx, 2 * nominal.cy - cy,
                        nominal.dist_model, nominal.dist)
    wx, wy = warp_maps(wrong, nominal, R_nc)
    clean, calib = images(runs["clean"])[::8], images(runs["clean_calib"])[::8]
    inner = (slice(8, -8), slice(8, -8))

    def residual(dx, dy, maps=(mx, my)):
        return float(np.mean([np.mean(np.abs(cv2.remap(a, maps[0] + dx, maps[1] + dy, cv2.INTER_CUBIC) - b)[inner])
                              for a, b in zip(clean, calib)]))

    r_model = residual(0, 0)
    r_plain = float(np.mean([np.mean(np.abs(a - b)[inner]) for a, b in zip(clean, calib)]))
    r_wrong = residual(0, 0, (wx, wy))
    print(f"\n[realistic] mean abs difference to the miscalibrated frames: warped by the true "
          f"calibration {r_model:.2f}, unwarped {r_plain:.2f}, principal-point shift of the wrong "
          f"sign {r_wrong:.2f} gray levels")
    assert r_model < 0.35 * r_plain and r_model < 0.35 * r_wrong
    # the image shift is the one of the true calibration: no extra shift fits better (0.1 px grid)
    offs = np.arange(-0.3, 0.31, 0.1)
    grid = np.array([[residual(dx, dy) for dx in offs] for dy in offs])
    iy, ix = np.unravel_index(np.argmin(grid), grid.shape)
    assert abs(offs[ix]) < 0.05 and abs(offs[iy]) < 0.05, (offs[ix], offs[iy], grid)
    # near the principal point the content moves by about the principal-point shift plus the
    # rotation's: measured by phase correlation on the centre
    ic, jc = int(round(nominal.cy)), int(round(nominal.cx))
    pred = np.array([jc - mx[ic, jc], ic - my[ic, jc]])
    win = (slice(ic - 25, ic + 25), slice(jc - 30, jc + 30))
    meas = np.mean([cv2.phaseCorrelate(np.float64(a[win]), np.float64(b[win]))[0] for a, b in zip(clean, calib)], 0)
    assert np.linalg.norm(pred) > 0.8 and np.linalg.norm(meas - pred) < 0.25, (meas, pred)


def test_neutral_error_options_change_nothing(runs):
    d, n = runs["default"], runs["neutral"]
    files = all_files(d)
    assert files == all_files(n) and len(files) > 50
    for rel in files:
        if rel != "simulation.json":
            assert (d / rel).read_bytes() == (n / rel).read_bytes(), rel
    sd, sn = sim_json(d), sim_json(n)
    for s in (sd, sn):
        for k in ("wall_time_s", "render_fps", "out"):
            s.pop(k)
    assert sd == sn


def test_presets():
    from mono_msckf_tools.simulate import parse_args
    base = ["--trajectory", "figure8", "--out", "x"]
    a = parse_args(base)
    assert (a.intrinsics_error_pct, a.extrinsic_rot_error_deg, a.extrinsic_trans_error_mm,
            a.imu_scale_error_pct, a.imu_misalignment_deg, a.bias_walk_factor) == (0, 0, 0, 0, 0, 1)
    a = parse_args(base + ["--calib-error"])
    assert (a.intrinsics_error_pct, a.extrinsic_rot_error_deg, a.extrinsic_trans_error_mm) == (0.5, 0.3, 5.0)
    assert a.imu_scale_error_pct == 0 and a.bias_walk_factor == 1
    a = parse_args(base + ["--realistic", "--time-offset-ms", "2.5"])
    assert (a.intrinsics_error_pct, a.extrinsic_rot_error_deg, a.extrinsic_trans_error_mm,
            a.imu_scale_error_pct, a.imu_misalignment_deg, a.bias_walk_factor) == (0.5, 0.3, 5.0, 0.2, 0.07, 1)
    assert a.time_offset_ms == 2.5 and not a.hard and a.motion_blur_ms == 0 and a.vibration == "still"
    assert parse_args(base + ["--realistic"]).time_offset_ms == 0
    # explicit values win, also abbreviated or as --opt=value
    a = parse_args(base + ["--realistic", "--bias-instability", "--extrinsic-rot=0.1",
                           "--imu-scale-error-pct", "0.3", "--bias-walk-factor=5"])
    assert (a.extrinsic_rot_error_deg, a.imu_scale_error_pct, a.bias_walk_factor) == (0.1, 0.3, 5.0)
    assert a.intrinsics_error_pct == 0.5 and parse_args(base + ["--bias-instability"]).bias_walk_factor == 3
    # --hard is unchanged and sets none of them
    h, hr = parse_args(base + ["--hard"]), parse_args(base + ["--hard", "--realistic"])
    for key in ("vibration", "motion_blur_ms", "gain_jitter", "gain_steps", "time_offset_ms"):
        assert getattr(h, key) == getattr(hr, key), key
    assert h.intrinsics_error_pct == 0 and h.imu_scale_error_pct == 0 and h.bias_walk_factor == 1


@pytest.mark.parametrize("bad", [["--imu-scale-error-pct", "-1"], ["--imu-misalignment-deg", "nan"],
                                 ["--intrinsics-error-pct", "50"], ["--bias-walk-factor", "-2"]])
def test_bad_values_are_refused(tmp_path, capsys, bad):
    from mono_msckf_tools.simulate import main
    assert main(["--trajectory", "figure8", "--out", str(tmp_path / "o")] + bad) == 2
    assert bad[0] in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
