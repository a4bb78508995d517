"""scripts/simulate: EuRoC-format synthetic sequence (ASL folder + ROS bag) with ground truth.

Usage: scripts/simulate --trajectory NAME_OR_CSV --out DIR [--duration S] [--seed N] [--still S]
                        [--no-noise] [--camera YAML] [--time-offset-ms X] [--realistic]
                        [more options: --help]
"""
import argparse
import concurrent.futures
import json
import os
import sys
import time

import cv2
import numpy as np

from .asl import AslWriter
from .bag import BagWriter, TimeOrderedBag
from .camera import CameraModel, load_camera_yaml
from .errors import InputError
from .imu import ImuOptions, draw_imu_errors, synthesize_imu
from .render import Renderer, cache_dir
from .scene import build_scene
from .textures import cached_atlas
from .trajectory import BUILTIN_NAMES, make_trajectory


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="simulate", formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Render a EuRoC-like sequence: camera images (with lens distortion) of a "
                    "textured room, 200 Hz IMU with ADIS16448 noise, ground truth. Writes "
                    "DIR/mav0/... (EuRoC ASL folder) and DIR/data.bag (/cam0/image_raw, /imu0, "
                    "/groundtruth).")
    p.add_argument("--trajectory", required=True,
                   help=f"built-in ({', '.join(BUILTIN_NAMES)}) or a EuRoC ground-truth CSV")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--duration", type=float, default=None,
                   help="seconds of motion to use (default: whole CSV, 60 s for built-ins); "
                        "the still period comes on top")
    p.add_argument("--seed", type=int, default=0, help="seed of scene, textures and noise")
    p.add_argument("--still", type=float, default=3.0, help="still seconds at the first pose")
    p.add_argument("--no-noise", action="store_true",
                   help="ideal IMU: no white noise, no biases, no vibration")
    p.add_argument("--camera", default=None, help="camera sensor.yaml (EuRoC format); default EuRoC cam0")
    p.add_argument("--vibration", choices=("still", "all", "off"), default="still",
                   help="rotor vibration on the IMU: during the still start, always, or never")
    p.add_argument("--image-noise", type=float, default=1.5, help="image noise std (gray levels)")
    p.add_argument("--motion-blur-ms", type=float, default=0.0,
                   help="exposure time for motion blur (0 = off; costs 5 renders per frame)")
    p.add_argument("--brightness-var", type=float, default=0.0,
                   help="relative amplitude of slow global brightness changes (e.g. 0.1)")
    p.add_argument("--gain-jitter", type=float, default=0.0,
                   help="per-frame relative std of the image gain (auto-exposure flicker, e.g. 0.03)")
    p.add_argument("--gain-steps", type=float, default=0.0,
                   help="largest relative exposure step (e.g. 0.25): the gain jumps to a new level "
                        "every 1.5-4 s, the first step within the first second")
    p.add_argument("--hard", action="store_true",
                   help="a hard camera: rotor vibration always, 5 ms motion blur, gain jitter 0.03 and "
                        "exposure steps up to 0.25 (explicit options given as well win)")
    p.add_argument("--texture-size", type=int, default=2048, choices=(256, 512, 1024, 2048),
                   help="texture tile size in texels (smaller: faster start, coarser detail)")
    p.add_argument("--time-offset-ms", type=float, default=0.0,
                   help="unsynchronized camera: every image time stamp (cam0/data.csv, file names, "
                        "bag header and record time) is this many ms later than the instant it was "
                        "rendered at; IMU and ground truth keep the true clock. Kalibr's "
                        "timeshift_cam_imu (t_imu = t_cam + shift) is then minus this; both are in "
                        "simulation.json. Negative: stamped early. --hard does not change it")
    # errors a real system has and its sensor.yaml files do not describe: the images / IMU readings
    # are made with them, cam0/sensor.yaml and imu0/sensor.yaml keep the nominal values
    p.add_argument("--calib-error", action="store_true",
                   help="a miscalibrated camera: --intrinsics-error-pct 0.5, --extrinsic-rot-error-deg "
                        "0.3, --extrinsic-trans-error-mm 5 (explicit options given as well win)")
    p.add_argument("--intrinsics-error-pct", type=float, default=0.0,
                   help="P: the images are rendered with fu * (1 + P/100), fv * (1 - 0.75 P/100) and "
                        "the principal point moved by (1.2, -0.8) px per 0.5 %% (EuRoC cam0; scaled "
                        "with fu); cam0/sensor.yaml keeps the nominal intrinsics")
    p.add_argument("--extrinsic-rot-error-deg", type=float, default=0.0,
                   help="the rendered camera is rotated by this angle about a seeded axis relative to "
                        "the written T_BS")
    p.add_argument("--extrinsic-trans-error-mm", type=float, default=0.0,
                   help="the rendered camera is moved by this distance along a seeded direction "
                        "relative to the written T_BS")
    p.add_argument("--imu-scale-error-pct", type=float, default=0.0,
                   help="S: per-axis gyroscope and accelerometer scale factors drawn uniformly in "
                        "1 +- S/100 (not in imu0/sensor.yaml)")
    p.add_argument("--imu-misalignment-deg", type=float, default=0.0,
                   help="every gyroscope and accelerometer sensing axis tilted by this angle in a "
                        "seeded direction (axes non-orthogonal; not in imu0/sensor.yaml)")
    p.add_argument("--bias-instability", action="store_true",
                   help="biases random-walk 3x faster than imu0/sensor.yaml's random-walk densities "
                        "say (--bias-walk-factor 3; an explicit --bias-walk-factor wins)")
    p.add_argument("--bias-walk-factor", type=float, default=1.0,
                   help="true bias random-walk densities = this times the written ones")
    p.add_argument("--realistic", action="store_true",
                   help="errors of a real system: --calib-error, --imu-scale-error-pct 0.2, "
                        "--imu-misalignment-deg 0.07 (explicit options given as well win; add "
                        "--bias-instability and --time-offset-ms X as wanted). Changes neither --hard "
                        "nor the time offset")
    p.add_argument("--knot-spacing", type=float, default=0.1, help="trajectory spline knot spacing (s)")
    p.add_argument("--no-bag", action="store_true", help="write the ASL folder only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    if args.hard:
        given = sys.argv[1:] if argv is None else argv
        explicit = set(a.split("=")[0] for a in given if a.startswith("--"))
        for key, value in (("vibration", "all"), ("motion_blur_ms", 5.0), ("gain_jitter", 0.03),
                           ("gain_steps", 0.25)):
            if "--" + key.replace("_", "-") not in explicit:
                setattr(args, key, value)
    presets = {}
    if args.calib_error or args.realistic:
        presets.update(intrinsics_error_pct=0.5, extrinsic_rot_error_deg=0.3, extrinsic_trans_error_mm=5.0)
    if args.realistic:
        presets.update(imu_scale_error_pct=0.2, imu_misalignment_deg=0.07)
    if args.bias_instability:
        presets.update(bias_walk_factor=3.0)
    if presets:
        # which of them the command line sets (abbreviated or --opt=value too): parse again into a
        # namespace holding a marker, which argparse leaves in place for options not given
        unset = object()
        given = p.parse_args(argv, namespace=argparse.Namespace(**{k: unset for k in presets}))
        for key, value in presets.items():
            if getattr(given, key) is unset:
                setattr(args, key, value)
    return args


def error_options(args):
    """Checks the calibration / IMU error options; InputError on a bad one."""
    limits = (("intrinsics_error_pct", 20.0), ("extrinsic_rot_error_deg", 10.0),
              ("extrinsic_trans_error_mm", 500.0), ("imu_scale_error_pct", 10.0),
              ("imu_misalignment_deg", 5.0), ("bias_walk_factor", 1000.0))
    for key, bound in limits:
        v = getattr(args, key)
        if not (np.isfinite(v) and abs(v) <= bound):
            raise InputError(None, None, f"--{key.replace('_', '-')} must be a finite number within "
                             f"+-{bound:g}")
    for key in ("imu_scale_error_pct", "imu_misalignment_deg", "bias_walk_factor"):
        if getattr(args, key) < 0:
            raise InputError(None, None, f"--{key.replace('_', '-')} must be >= 0")


def gain_sequence(t_cam, brightness_var, jitter, steps, rng):
    """Image gain per frame: slow brightness changes, exposure steps held between random times,
    per-frame jitter. A gain of 1 is the scene as textured."""
    phase = rng.uniform(0, 2 * np.pi)
    gain = 1.0 + brightness_var * np.sin(2 * np.pi * t_cam / 9.0 + phase) * np.sin(2 * np.pi * t_cam / 23.0)
    if steps > 0:
        level = np.ones_like(t_cam)
        t_next = rng.uniform(0.2, 1.0)
        while t_next < t_cam[-1]:
            level[t_cam >= t_next] = 1.0 + rng.uniform(-steps, steps)
            t_next += rng.uniform(1.5, 4.0)
        gain = gain * level
    if jitter > 0:
        gain = gain * (1.0 + jitter * rng.standard_normal(t_cam.shape))
    return np.clip(gain, 0.05, None)


def camera_pose(traj, camera, t):
    """(R_wc, p_wc) of the camera at relative times t: T_wc = T_wb T_BS."""
    Rwb = traj.rotation(t)
    pwb = traj.position(t)
    T = camera.T_BS
    return Rwb @ T[:3, :3], pwb + Rwb @ T[:3, 3]


N_TILES = 10


def build_world(traj, camera, seed, image_noise, texture_size=2048, render_camera=None):
    """Scene (laid out around the trajectory of `camera`) and a renderer of render_camera
    (default: camera; the true, miscalibrated camera under the calibration-error options, with the
    same scene)."""
    rng_scene = np.random.default_rng([seed, 1])
    ts = np.linspace(traj.t_begin_s, traj.t_end_s, 4000)
    _, p_cam = camera_pose(traj, camera, ts)
    atlas = cached_atlas(seed, N_TILES, texture_size, cache_dir())
    # texel size follows the tile size so that a wall looks the same whatever the tile size
    scene = build_scene(np.vstack([traj.position(ts), p_cam]), rng_scene, N_TILES,
                        texel_scale=2048.0 / texture_size)
    renderer = Renderer(camera if render_camera is None else render_camera, scene, atlas,
                            image_noise=image_noise)
    return scene, renderer


def run(args):
    t_start = time.time()
    camera = load_camera_yaml(args.camera) if args.camera else CameraModel.euroc_cam0()
    if args.still < 0:
        raise InputError(None, None, "--still must be >= 0")
    error_options(args)
    traj, info = make_trajectory(args.trajectory, args.duration, args.still, args.knot_spacing)
    # The error draws have their own RNG streams ([seed, 5] IMU, [seed, 6] camera), made only when
    # the option is on: the streams of the scene (1), textures (2), IMU noise (3) and gains (4) are
    # the same with and without them.
    imu_errors = None
    gyro_M = accel_M = None
    if args.imu_scale_error_pct > 0 or args.imu_misalignment_deg > 0:
        gyro_M, accel_M, imu_errors = draw_imu_errors(np.random.default_rng([args.seed, 5]),
                                                      args.imu_scale_error_pct, args.imu_misalignment_deg)
    imu_opts = ImuOptions(noise=not args.no_noise, vibration=args.vibration, gyro_matrix=gyro_M,
                          accel_matrix=accel_M, walk_factor=args.bias_walk_factor)
    err = imu_opts.validate()
    if err:
        raise InputError(None, None, err)
    calib = None
    render_camera = camera  # the camera the images are made with
    if args.intrinsics_error_pct or args.extrinsic_rot_error_deg or args.extrinsic_trans_error_mm:
        render_camera, calib = camera.with_calibration_error(
            args.intrinsics_error_pct, args.extrinsic_rot_error_deg, args.extrinsic_trans_error_mm,
            np.random.default_rng([args.seed, 6]))
    # the scene is laid out around the nominal camera: the same room and objects with and without
    # calibration error
    scene, renderer = build_world(traj, camera, args.seed, args.image_noise, args.texture_size,
                                  render_camera=render_camera)

    if not np.isfinite(args.time_offset_ms):
        raise InputError(None, None, "--time-offset-ms must be a finite number")
    delay_ns = int(round(args.time_offset_ms * 1e6))  # whole nanoseconds

    # time grids: IMU at 200 Hz from t = 0, camera at its rate on the same clock
    n_imu = int(np.floor(traj.t_end_s * imu_opts.rate_hz + 1e-9)) + 1
    t_imu = np.arange(n_imu) / imu_opts.rate_hz
    st_imu = traj.t0_ns + np.rint(t_imu * 1e9).astype(np.int64)
    n_cam = int(np.floor(traj.t_end_s * camera.rate_hz + 1e-9)) + 1
    t_cam = np.arange(n_cam) / camera.rate_hz
    # frame j is rendered (exposed) at t_cam[j] on the IMU clock and stamped delay_ns later
    st_cam = traj.t0_ns + np.rint(t_cam * 1e9).astype(np.int64) + np.int64(delay_ns)
    if st_cam.dtype != np.int64 or not np.all(np.diff(st_cam) > 0):
        raise AssertionError("image stamps are not strictly increasing int64 nanoseconds")
    if st_cam[0] < 0:
        raise InputError(None, None, f"--time-offset-ms {args.time_offset_ms:g} puts the first image "
                         f"stamp before 0 ns ({st_cam[0]})")

    imu = synthesize_imu(traj, t_imu, imu_opts, np.random.default_rng([args.seed, 3]), args.still)
    p_gt, v_gt = traj.position(t_imu), traj.velocity(t_imu)

    asl = AslWriter(args.out)
    asl.write_static(camera, imu_opts)  # the nominal calibration: what the filter is given
    if calib is not None:
        true_yaml = os.path.join(asl.mav, "cam0", "sensor_true.yaml")
        header, rest = render_camera.to_euroc_yaml().split("\n", 1)  # '%YAML:1.0' stays first
        with open(true_yaml, "w") as f:
            f.write(header + "\n# NOT for the filter: the true calibration the images were rendered "
                    "with (scripts/simulate calibration error); the filter is given sensor.yaml\n" + rest)
        calib["true_sensor_yaml"] = os.path.relpath(true_yaml, args.out)
    asl.write_imu(st_imu, imu["gyro"], imu["accel"])
    asl.write_groundtruth(st_imu, p_gt, imu["quat"], v_gt, imu["bias_gyro"], imu["bias_accel"])
    bag_path = os.path.join(args.out, "data.bag")
    bag = None
    if not args.no_bag:
        bag = TimeOrderedBag(BagWriter(bag_path, imu_opts), st_imu, imu["gyro"], imu["accel"],
                             st_imu, p_gt, imu["quat"])

    blur_s = max(0.0, args.motion_blur_ms) * 1e-3
    n_sub = 5 if blur_s > 0 else 1
    for name in ("gain_jitter", "gain_steps", "brightness_var"):
        if not getattr(args, name) >= 0:
            raise InputError(None, None, f"--{name.replace('_', '-')} must be >= 0")
    gains = gain_sequence(t_cam, args.brightness_var, args.gain_jitter, args.gain_steps,
                          np.random.default_rng([args.seed, 4]))
    png_params = [cv2.IMWRITE_PNG_COMPRESSION, 1,
                  cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY]  # 2.5x faster, smaller
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=2)
    pending = []
    try:
        from tqdm import tqdm
        bar = tqdm(total=n_cam, unit="frame", disable=args.no_progress, file=sys.stderr)
    except ImportError:  # pragma: no cover
        bar = None
    t_render0 = time.time()
    for j in range(n_cam):
        tj = t_cam[j]
        sub_t = tj + (np.linspace(-0.5, 0.5, n_sub) * blur_s if n_sub > 1 else np.zeros(1))
        sub_t = np.clip(sub_t, traj.t_begin_s, traj.t_end_s)
        Rwc, pwc = camera_pose(traj, render_camera, sub_t)
        gain = float(gains[j])
        seed_j = (args.seed * 1_000_003 + j) * 2654435761 + 1
        if n_sub == 1:
            img = renderer.render(Rwc[0], pwc[0], gain=gain, noise_seed=seed_j)
        else:
            acc = np.zeros(renderer.shape, np.float32)
            for k in range(n_sub):  # noise only once: add it to the average below
                acc += renderer.render(Rwc[k], pwc[k], gain=gain, noise_seed=0)
            rng = np.random.default_rng(seed_j)
            acc = acc / n_sub + rng.standard_normal(acc.shape).astype(np.float32) * args.image_noise
            img = np.clip(acc + 0.5, 0, 255).astype(np.uint8)
        pending.append(pool.submit(cv2.imwrite, asl.image_path(st_cam[j]), img, png_params))
        asl.add_image(st_cam[j])
        if bag is not None:
            bag.image(st_cam[j], img)
        if len(pending) > 8:
            pending.pop(0).result()
        if bar is not None:
            bar.update(1)
    for f in pending:
        if not f.result():
            raise OSError(f"could not write an image under {asl.cam_dir}")
    pool.shutdown()
    if bar is not None:
        bar.close()
    render_s = time.time() - t_render0
    asl.finish_camera()
    if bag is not None:
        bag.finish()
    summary = {
        "trajectory": traj.name, "out": os.path.abspath(args.out), "seed": args.seed,
        "duration_s": traj.t_end_s, "still_s": args.still, "frames": n_cam, "imu_samples": n_imu,
        "camera": f"{camera.source} {camera.width}x{camera.height} @ {camera.rate_hz:g} Hz",
        "scene": scene.describe(), "render_kernel": "c++",
        "render_fps": n_cam / max(render_s, 1e-9),
        "fit_rms_pos_m": info["fit_rms_pos_m"], "fit_rms_rot_deg": info["fit_rms_rot_deg"],
        "imu_noise": imu_opts.noise, "vibration": args.vibration if imu_opts.noise else "off",
        "motion_blur_ms": args.motion_blur_ms, "gain_jitter": args.gain_jitter, "gain_steps": args.gain_steps,
        "gain_min": float(gains.min()), "gain_max": float(gains.max()),
        # image stamp = exposure instant (IMU clock) + delay; Kalibr: t_imu = t_cam + timeshift
        "image_stamp_delay_ns": delay_ns, "image_stamp_delay_s": delay_ns * 1e-9,
        "true_timeshift_cam_imu_s": -delay_ns * 1e-9,
        "wall_time_s": time.time() - t_start}
    # truth of the errors the written sensor.yaml files do not describe (only when an option is on:
    # the default simulation.json keeps its keys)
    if calib is not None:
        summary["camera_calibration_error"] = calib
    if imu_errors is not None:
        summary["imu_errors"] = imu_errors
    if args.bias_walk_factor != 1.0:
        on = imu_opts.noise
        summary["bias_instability"] = {
            "walk_factor": args.bias_walk_factor,
            "written_gyro_random_walk": imu_opts.gyro_walk, "written_accel_random_walk": imu_opts.accel_walk,
            "true_gyro_random_walk": imu_opts.gyro_walk * args.bias_walk_factor if on else 0.0,
            "true_accel_random_walk": imu_opts.accel_walk * args.bias_walk_factor if on else 0.0}
    with open(os.path.join(args.out, "simulation.json"), "w") as f:
        json.dump(summary, f, indent=2)
    return summary


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        s = run(args)
    except InputError as e:
        print(f"simulate: error: {e}", file=sys.stderr)
        return 2
    mav = os.path.join(s["out"], "mav0")
    print(f"trajectory   {s['trajectory']} ({s['duration_s']:.1f} s incl. {s['still_s']:g} s still; "
          f"spline fit rms {s['fit_rms_pos_m'] * 1000:.2f} mm / {s['fit_rms_rot_deg']:.3f} deg)")
    print(f"scene        {s['scene']}")
    print(f"camera       {s['camera']}, renderer {s['render_kernel']} at {s['render_fps']:.1f} frames/s")
    print(f"wrote        {mav}/cam0/data/*.png ({s['frames']} images), cam0/data.csv, cam0/sensor.yaml")
    if s["image_stamp_delay_ns"]:
        print(f"time offset  image stamps {s['image_stamp_delay_s'] * 1e3:g} ms after the exposure "
              f"(true timeshift_cam_imu {s['true_timeshift_cam_imu_s']:+g} s)")
    if "camera_calibration_error" in s:
        c = s["camera_calibration_error"]
        print(f"calibration  images rendered with intrinsics {c['intrinsics_error_pct']:g} %, "
              f"extrinsic rotation {c['extrinsic_rot_error_deg']:g} deg, translation "
              f"{c['extrinsic_trans_error_mm']:g} mm off cam0/sensor.yaml (truth: "
              f"{c['true_sensor_yaml']}, simulation.json)")
    if "imu_errors" in s:
        e = s["imu_errors"]
        print(f"imu errors   scale factors within +-{e['scale_error_pct']:g} %, axes tilted "
              f"{e['misalignment_deg']:g} deg (not in imu0/sensor.yaml; truth in simulation.json)")
    if "bias_instability" in s:
        print(f"bias walk    {s['bias_instability']['walk_factor']:g} x imu0/sensor.yaml's random-walk "
              "densities")
    print(f"wrote        {mav}/imu0/data.csv ({s['imu_samples']} samples, noise "
          f"{'on' if s['imu_noise'] else 'off'}, vibration {s['vibration']}), imu0/sensor.yaml")
    print(f"wrote        {mav}/state_groundtruth_estimate0/data.csv, body.yaml")
    if not args.no_bag:
        print(f"wrote        {os.path.join(s['out'], 'data.bag')} (/cam0/image_raw, /imu0, /groundtruth)")
    print(f"wrote        {os.path.join(s['out'], 'simulation.json')}; total {s['wall_time_s']:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
